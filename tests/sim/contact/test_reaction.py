"""Reaction on a dynamic target: total linear and angular momentum are conserved.

Reference: conservation laws. A node strikes a free-floating, free-rotating cube off-centre
and obliquely (normal force, damping and friction all act, giving the cube a torque). The
contact impulse on the node and the reaction wrench on the cube (``reaction_wrench`` with the
node centre as the point of application) cancel in linear and angular momentum exactly, and
a symplectic-Euler drift conserves both for point masses and a cube with isotropic inertia —
so the totals must hold to rounding (1e-12 relative).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from sim.physics.contact.forces import implicit_contact_velocity_update
from sim.physics.contact.params import ContactParams
from sim.physics.contact.persistence import new_contact_state, update_sphere_contacts
from sim.physics.contact.polyhedron import box_vertices, compile_polyhedron
from sim.physics.contact.reaction import reaction_wrench


def test_dynamic_target_conserves_momentum_through_contact() -> None:
    """Linear and angular momentum of node + cube constant (1e-12) through a contact."""
    side = 1.15
    cube = compile_polyhedron(box_vertices([side / 2] * 3))
    M, m, r_node = 20.0, 0.05, 0.0005
    inertia = M * side**2 / 6.0  # isotropic for a cube
    prm = ContactParams(K=2e4, d_c=1.0)
    P, V = np.zeros(3), np.zeros(3)
    R, w = np.eye(3), np.array([0.01, 0.02, 0.03])
    r, v = np.array([0.3, -1.0, 0.2]), np.array([0.5, 3.0, -0.4])
    state = new_contact_state(1)
    dt = 2e-5

    def momenta():
        lin = m * v + M * V
        ang = m * np.cross(r, v) + M * np.cross(P, V) + inertia * w
        return lin, ang

    lin0, ang0 = momenta()
    touched = 0
    for _ in range(40000):
        c = update_sphere_contacts(state, (R.T @ (r - P))[None], r_node, cube)
        if len(c.nodes):
            touched += 1
            n_i = (R @ c.normal[0])[None]
            v_surf = V + np.cross(w, r - P)
            v_rel = (v - v_surf)[None]
            f_el = prm.K * (-c.signed_distance) ** prm.n
            _, f, _ = implicit_contact_velocity_update(v_rel, n_i, f_el, dt, m, prm, v_rel)
            F, tau = reaction_wrench(f, r[None], P)
            v = v + dt * f[0] / m
            V = V + dt * F / M
            w = w + dt * tau / inertia
        r, P = r + dt * v, P + dt * V
        R = Rotation.from_rotvec(w * dt).as_matrix() @ R
    lin1, ang1 = momenta()
    assert touched > 100 and state.active.sum() == 0  # it hit, and left
    assert np.linalg.norm(np.cross(w, [0.01, 0.02, 0.03])) > 1e-6  # the hit spun the cube
    np.testing.assert_allclose(lin1, lin0, rtol=0, atol=1e-12 * np.linalg.norm(lin0))
    np.testing.assert_allclose(ang1, ang0, rtol=0, atol=1e-12 * np.linalg.norm(ang0))


def test_reaction_wrench_closed_form() -> None:
    """Two forces: sum is -Σf, torque is -Σ (p - c) × f (direct evaluation)."""
    f = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]])
    p = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.5]])
    F, tau = reaction_wrench(f, p, np.array([0.0, 0.0, 0.5]))
    np.testing.assert_allclose(F, [-1.0, -2.0, 0.0])
    np.testing.assert_allclose(tau, -(np.cross([0, 1, -0.5], f[0]) + np.cross([1, 0, 0], f[1])))
