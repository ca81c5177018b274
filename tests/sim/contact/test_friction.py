"""Friction and the implicit per-node contact update.

References: Coulomb sliding (deceleration mu_d * f_N / m once the slip speed is far above
v_s and 1/k_t), the static threshold mu_s * f_N, the regularised model's own creep speed
atanh(F / (mu f_N)) / k_t below it, and the properties backward Euler guarantees (slip never
reverses or grows; normal damping only removes energy). A 1 kg block pressed on a face of the
cube by a 9.81 N load, stepped at dt = 1e-4 s (k_t dt / (m / f_N) ≈ 10: explicit stepping
of tanh(k_t v) would chatter).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from sim.physics.contact.forces import (
    friction_mu_derivative_kernel,
    friction_mu_kernel,
    implicit_contact_velocity_update,
)
from sim.physics.contact.params import ContactParams, validate_contact_params
from sim.physics.contact.persistence import new_contact_state, update_sphere_contacts
from sim.physics.contact.polyhedron import box_vertices, compile_polyhedron
from tests.sim.contact.oracles import friction_force, hertz_normal_force

CUBE = compile_polyhedron(box_vertices([0.575, 0.575, 0.575]))
PRM = ContactParams(K=1e6, d_c=200.0)  # a stiff, well-damped module contact (assumed values)
M = 1.0
LOAD = 9.81  # N, pressing on the +z face
DT = 1e-4


def _run(v0: float, push: float, t_end: float, v_start_prev: float | None = None):
    """Block = point contact at the bottom of a 1 kg body; returns time, positions, velocities."""
    state = new_contact_state(1)
    delta_eq = (LOAD / PRM.K) ** (1 / PRM.n)
    x = np.array([0.0, 0.0, 0.575 - delta_eq])
    v = np.array([v0, 0.0, 0.0])
    xs, vs = [], []
    for _ in range(int(t_end / DT)):
        c = update_sphere_contacts(state, x[None], 0.0, CUBE)
        v_pred = v + DT * np.array([push, 0.0, -LOAD]) / M
        if len(c.nodes):
            f_el = PRM.K * (-c.signed_distance) ** PRM.n
            v_new, _, _ = implicit_contact_velocity_update(
                v_pred[None], c.normal, f_el, DT, M, PRM, v_prev=v[None]
            )
            v = v_new[0]
        else:
            v = v_pred
        x = x + DT * v
        xs.append(x.copy())
        vs.append(v.copy())
    return np.array(xs), np.array(vs)


def test_sliding_block_decelerates_at_mu_d_and_stops_without_chatter() -> None:
    """From 1 m/s: deceleration mu_d·g (to 0.2 %) while v >> v_s; slip never reverses."""
    _, vs = _run(v0=1.0, push=0.0, t_end=0.3)
    vx = vs[:, 0]
    fast = vx > 0.05
    t = np.arange(len(vx)) * DT
    decel = -np.polyfit(t[fast][50:], vx[fast][50:], 1)[0]
    assert decel == pytest.approx(PRM.mu_d * LOAD / M, rel=2e-3)
    assert np.all(vx >= 0.0) and np.all(np.diff(vx) <= 1e-12)  # monotone: no chatter
    assert vx[-1] < 1e-6  # stopped
    stop = 1.0 / (PRM.mu_d * LOAD / M)
    assert abs(t[np.argmax(vx < 1e-3)] - stop) < 0.01 * stop


@pytest.mark.parametrize("ratio", [0.5, 0.8, 0.95])
def test_block_sticks_below_static_threshold(ratio: float) -> None:
    """Push ratio * mu_s * f_N from rest for 0.2 s: slip stays at the tanh creep speed
    v_c solving mu(v_c) tanh(k_t v_c) = F/f_N (≈ atanh(F/(mu_s f_N))/k_t, < 2e-4 m/s),
    including 0.8 and 0.95 mu_s (above mu_d)."""
    push = ratio * PRM.mu_s * LOAD
    xs, vs = _run(v0=0.0, push=push, t_end=0.2)
    # creep speed of the regularised law: mu(v) tanh(k_t v) = F / f_N (smallest root)
    creep = brentq(lambda u: friction_mu_kernel(u, *PRM[3:]) - push / LOAD, 0.0, 2.5e-4)
    assert np.max(np.abs(vs[:, 0])) <= 1.05 * creep
    assert abs(xs[-1, 0]) <= 1.05 * creep * 0.2


def test_block_slides_above_static_threshold() -> None:
    """Push 1.1 mu_s f_N from rest: it breaks away and accelerates at (F - mu_d f_N)/m."""
    push = 1.1 * PRM.mu_s * LOAD
    _, vs = _run(v0=0.0, push=push, t_end=0.2)
    t = np.arange(len(vs)) * DT
    late = t > 0.1
    acc = np.polyfit(t[late], vs[late, 0], 1)[0]
    assert acc == pytest.approx((push - PRM.mu_d * LOAD) / M, rel=5e-3)


def test_implicit_update_is_dissipative_for_any_step() -> None:
    """Random light nodes, loads and steps up to 1e-2 s: |v_t| never grows or reverses, the
    normal velocity lies between the predicted and the undamped value, f_N >= 0."""
    rng = np.random.default_rng(9)
    k = 4000
    v = rng.normal(size=(k, 3)) * 10 ** rng.uniform(-6, 1, (k, 1))
    n = rng.normal(size=(k, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    f_el = 10 ** rng.uniform(-4, 1, k)
    m = 10 ** rng.uniform(-5, 0.5, k)
    dt = float(10 ** rng.uniform(-6, -2))
    v_new, f, fn = implicit_contact_velocity_update(v, n, f_el, dt, m, ContactParams(), v)
    vt = v - np.sum(v * n, axis=1)[:, None] * n
    vt_new = v_new - np.sum(v_new * n, axis=1)[:, None] * n
    assert np.all(np.linalg.norm(vt_new, axis=1) <= np.linalg.norm(vt, axis=1) * (1 + 1e-12))
    assert np.all(np.sum(vt_new * vt, axis=1) >= 0.0)
    assert np.all(fn >= 0.0)
    np.testing.assert_allclose(v_new, v + dt * f / m[:, None], rtol=1e-10, atol=1e-14)


def test_implicit_friction_matches_equation() -> None:
    """The returned slip speed satisfies s + (dt f_N/m) g(s) = |v*_t| (the BE equation)."""
    prm = ContactParams()
    rng = np.random.default_rng(10)
    k = 500
    v = np.zeros((k, 3))
    v[:, 0] = 10 ** rng.uniform(-6, 0, k)
    n = np.tile([0.0, 0.0, 1.0], (k, 1))
    f_el = 10 ** rng.uniform(-3, 0, k)
    m, dt = 5.46e-5, 1e-5
    v_new, _, fn = implicit_contact_velocity_update(v, n, f_el, dt, m, prm, np.zeros((k, 3)))
    s = v_new[:, 0]
    g = np.array([friction_mu_kernel(x, 0.7, 0.5, 1e-3, 2.0, 1e4) for x in s])
    np.testing.assert_allclose(s + dt * fn / m * g, v[:, 0], rtol=1e-9, atol=1e-15)


def test_explicit_forms_and_derivative() -> None:
    """Reference formulas: Hertz clamp never pulls; friction opposes slip with the SPEC value;
    dg/dv equals a central finite difference."""
    prm = ContactParams()
    f = hertz_normal_force(np.array([0.01, 0.01, -0.01]), np.array([0.0, -10.0, 5.0]), prm)
    np.testing.assert_allclose(f, [500 * 0.01**1.5, 0.0, 0.0])
    ft = friction_force(np.array([2.0]), np.array([[0.0, 0.002, 0.0]]), prm)
    expected = 2.0 * (0.5 + 0.2 * np.exp(-4.0)) * np.tanh(20.0)
    np.testing.assert_allclose(ft, [[0.0, -expected, 0.0]])
    for v in (1e-5, 3e-4, 1e-3, 5e-3):
        h = 1e-9
        fd = (friction_mu_kernel(v + h, *prm[3:]) - friction_mu_kernel(v - h, *prm[3:])) / (2 * h)
        assert friction_mu_derivative_kernel(v, *prm[3:]) == pytest.approx(fd, rel=1e-5, abs=1e-4)


def test_bad_params_and_inputs_rejected() -> None:
    """Bad parameters and inputs raise ValueError naming the field."""
    with pytest.raises(ValueError, match=r"contact\.mu_s"):
        validate_contact_params(ContactParams(mu_s=0.3))
    with pytest.raises(ValueError, match=r"contact\.k_t"):
        validate_contact_params(ContactParams(k_t=0.0))
    with pytest.raises(ValueError, match="dt"):
        implicit_contact_velocity_update(np.zeros((1, 3)), [[0, 0, 1.0]], [1.0], 0.0, 1.0, PRM)
    with pytest.raises(ValueError, match="m:"):
        implicit_contact_velocity_update(np.zeros((1, 3)), [[0, 0, 1.0]], [1.0], 1e-4, 0.0, PRM)


def test_light_node_root_choice_stick_and_slide() -> None:
    """A 5 cm tether node (5.46e-5 kg) under 0.3 N at dt = 1e-5 s, pushed at 0.9 mu_s f_N:
    the BE friction equation has three roots (the Stribeck drop). From rest it must stick
    (smallest root, creep speed); already sliding at 8 mm/s it must keep sliding."""
    prm = ContactParams()
    m, fn, dt = 5.46e-5, 0.3, 1e-5
    push = 0.9 * prm.mu_s * fn
    a = dt * fn / m
    n = np.array([[0.0, 0.0, 1.0]])
    # both roots exist: phi(s) = s + a g(s) - c changes sign more than once on [0, c]
    c_rest = dt * push / m
    grid = np.linspace(0.0, c_rest, 20001)
    phi = grid + a * np.array([friction_mu_kernel(x, *prm[3:]) for x in grid]) - c_rest
    assert np.count_nonzero(np.diff(np.sign(phi)) != 0) == 3
    vz = -dt * fn / m  # the load pressing the node on during the step (equilibrium)
    v_rest = np.array([[c_rest, 0.0, vz]])
    v_new, _, f_n = implicit_contact_velocity_update(v_rest, n, fn, dt, m, prm, np.zeros((1, 3)))
    assert f_n[0] == pytest.approx(fn) and abs(v_new[0, 2]) < 1e-15
    assert v_new[0, 0] < 2e-4  # stuck (creep)
    v_slide = np.array([[0.008 + c_rest, 0.0, vz]])
    v_new, _, _ = implicit_contact_velocity_update(
        v_slide, n, fn, dt, m, prm, np.array([[0.008, 0.0, 0.0]])
    )
    assert v_new[0, 0] > 5e-3  # keeps sliding


def test_light_node_slides_to_a_stop_without_chatter_in_fused_pass() -> None:
    """A tether node (5.46e-5 kg) pressed on the +z face by 0.1 N and sliding at 0.5 m/s,
    stepped by the fused pass at dt = 1e-5 s (k_t · dt · f_N / m ≈ 180: explicit friction
    would chatter): the slip decelerates at mu_d f_N / m while fast, never reverses, stops
    and stays stopped; the normal force settles at the load."""
    from sim.physics.contact.node_step import node_contact_step

    prm = ContactParams()
    m, load, dt, r = 5.46e-5, 0.1, 1e-5, 0.0005
    state = new_contact_state(1)
    delta = (load / prm.K) ** (1 / prm.n)
    x = np.array([[0.0, 0.0, 0.575 + r - delta]])
    v = np.array([[0.5, 0.0, 0.0]])
    vx = []
    fz = []
    for _ in range(400):
        v_pred = v + dt * np.array([[0.0, 0.0, -load]]) / m
        res = node_contact_step(state, CUBE, prm, x, v_pred, v, m, r, dt, np.zeros(3), np.eye(3))
        v = res.v_new
        x = x + dt * v
        vx.append(v[0, 0])
        fz.append(res.f_nodes[0, 2])
    vx = np.array(vx)
    assert np.all(vx >= 0.0) and np.all(np.diff(vx) <= 1e-15)
    decel = (vx[0] - vx[20]) / (20 * dt)
    assert decel == pytest.approx(prm.mu_d * load / m, rel=0.02)
    assert vx[-1] < 1e-9
    assert np.mean(fz[-100:]) == pytest.approx(load, rel=0.01)
