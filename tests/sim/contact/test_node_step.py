"""The fused compiled contact pass equals the composition of the public pieces.

Reference: ``update_sphere_contacts`` + ``implicit_contact_velocity_update`` +
``reaction_wrench`` applied by hand in the target frame, for a moving, rotating target with
nodes scattered around (and into) its surface over several steps (so persistence is
exercised on both paths identically).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from sim.physics.contact.forces import implicit_contact_velocity_update
from sim.physics.contact.node_step import node_contact_step
from sim.physics.contact.params import ContactParams
from sim.physics.contact.persistence import new_contact_state, update_sphere_contacts
from sim.physics.contact.polyhedron import box_vertices, compile_polyhedron
from sim.physics.contact.reaction import reaction_wrench


def test_fused_pass_equals_composition() -> None:
    """Velocities, node forces and target wrench agree to 1e-12 over 5 steps."""
    rng = np.random.default_rng(12)
    cube = compile_polyhedron(box_vertices([0.575] * 3))
    prm = ContactParams()
    n, radius, dt = 121, 0.0005, 1e-5
    R = Rotation.random(random_state=3).as_matrix()
    p = np.array([0.1, -0.2, 0.05])
    com = p + np.array([0.01, 0.0, -0.02])
    V, w = np.array([0.02, 0.01, -0.03]), np.array([0.0175, 0.0087, 0.0035])
    # nodes near the surface: points on random faces, offset by ±2 mm, plus far ones
    local = rng.uniform(-0.575, 0.575, (n, 3))
    axis = rng.integers(0, 3, n)
    local[np.arange(n), axis] = np.sign(rng.normal(size=n)) * 0.575 + rng.uniform(-2e-3, 1e-3, n)
    local[:20] *= 3.0
    r = p + local @ R.T
    v_prev = rng.normal(scale=0.01, size=(n, 3))
    m = np.full(n, 5.46e-5)
    s1, s2 = new_contact_state(n), new_contact_state(n)
    for _ in range(5):
        v_pred = v_prev + rng.normal(scale=1e-4, size=(n, 3))
        res = node_contact_step(s1, cube, prm, r, v_pred, v_prev, m, radius, dt, p, R, com, V, w)
        c = update_sphere_contacts(s2, (r - p) @ R, radius, cube)
        idx = c.nodes
        n_I = c.normal @ R.T
        v_surf = V + np.cross(w, r[idx] - com)
        v_new, f, _ = implicit_contact_velocity_update(
            v_pred[idx] - v_surf, n_I, prm.K * (-c.signed_distance) ** prm.n, dt, m[idx], prm,
            v_prev[idx] - v_surf,
        )  # fmt: skip
        expect_v = v_pred.copy()
        expect_v[idx] = v_new + v_surf
        F, tau = reaction_wrench(f, r[idx], com)
        assert res.n_contacts == len(idx) > 20
        np.testing.assert_allclose(res.v_new, expect_v, rtol=0, atol=1e-12)
        np.testing.assert_allclose(res.f_nodes[idx], f, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(res.force_target, F, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(res.torque_target, tau, rtol=1e-9, atol=1e-12)
        assert abs(res.max_depth_m - np.max(-c.signed_distance)) < 1e-15
        np.testing.assert_array_equal(s1.active, s2.active)
        np.testing.assert_array_equal(s1.face, s2.face)
        v_prev = res.v_new
        r = r + dt * res.v_new
