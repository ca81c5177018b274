"""Rigid bodies: torque-free target, momentum through a capture with a dynamic target."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from sim.physics import run
from sim.physics.compile import compile_scene
from sim.scenes import load_scene


def _spin(dt: float, inertia: np.ndarray, w0: np.ndarray, horizon: float):
    model, state = compile_scene(
        load_scene(
            "capture-spin",
            {
                "horizon_s": horizon,
                "target": {
                    "inertia_T_kg_m2": inertia.tolist(),
                    "omega_T_deg_s": np.degrees(w0).tolist(),
                },
                "forces": {"contact": False, "module_contact": False, "friction": False},
                "initial": {"hub_position_I_m": [0.0, -50.0, 0.0], "velocity_I_m_s": [0, 0, 0]},
                "integrator": {"method": "implicit_euler", "dt_s": dt},
            },
        )
    )
    run.step(model, state, round(horizon / dt))
    return state


def test_torque_free_target_matches_euler_equations() -> None:
    """Reference: scipy ``solve_ivp`` (rtol 1e-11) of Euler's equations I ω̇ = −ω × I ω and
    q̇ = ½ q ⊗ ω for an asymmetric target. The angular momentum in I stays constant to
    rounding (the scheme updates L, not ω); the attitude error after 10 s is small and
    first order in the step (halving h halves it)."""
    inertia = np.array([30.0, 50.0, 70.0])
    w0 = np.radians([1.0, 6.0, 2.0])
    horizon = 10.0
    L0 = inertia * w0

    def rhs(_t, y):
        w, q = y[:3], y[3:]
        dw = -np.cross(w, inertia * w) / inertia
        x, yv, z, s = q
        dq = 0.5 * np.array(
            [s * w[0] + yv * w[2] - z * w[1], s * w[1] + z * w[0] - x * w[2],
             s * w[2] + x * w[1] - yv * w[0], -(x * w[0] + yv * w[1] + z * w[2])]
        )  # fmt: skip
        return np.concatenate([dw, dq])

    sol = solve_ivp(rhs, (0, horizon), np.concatenate([w0, [0, 0, 0, 1]]), rtol=1e-11, atol=1e-12)
    q_ref = Rotation.from_quat(sol.y[3:, -1] / np.linalg.norm(sol.y[3:, -1]))
    errs = []
    for dt in (2e-3, 1e-3):
        state = _spin(dt, inertia, w0, horizon)
        np.testing.assert_allclose(state.tL, L0, rtol=0, atol=1e-12 * np.abs(L0).max())
        errs.append((q_ref.inv() * Rotation.from_quat(state.tq)).magnitude())
    assert errs[1] < 3e-5
    assert 1.7 < errs[0] / errs[1] < 2.3


def test_dynamic_target_total_momentum_through_capture() -> None:
    """Reference: conservation of linear and angular momentum (all forces internal: tether,
    contact with the target and the reaction at the node / corner, friction impulses).
    Symplectic Euler conserves both to rounding through the first 0.12 s of capture-spin
    (the hub hits the face at ≈ 0.06 s)."""
    model, state = compile_scene(
        load_scene(
            "capture-spin",
            {"horizon_s": 0.12, "integrator": {"method": "symplectic_euler", "dt_s": 5e-6}},
        )
    )
    p0, h0 = run.momentum(model, state)
    res = run.simulate(model, state, samples=4)
    assert res.in_contact.max() > 10  # the capture has started
    assert res.summary["max_penetration_m"] > 0
    p1, h1 = run.momentum(model, state)
    scale_p = model.mass.sum() * 15.0
    np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-11 * scale_p)
    np.testing.assert_allclose(h1, h0, rtol=0, atol=1e-10 * max(np.abs(h0).max(), scale_p))
    assert np.linalg.norm(state.tv) > 1e-4  # the target took momentum


def test_kinematic_target_ignores_contact() -> None:
    """Reference: definition of a kinematic target — its motion is the torque-free one,
    unchanged by the capture's contact forces."""
    model, state = compile_scene(
        load_scene(
            "capture-spin",
            {"horizon_s": 0.1, "target": {"kind": "kinematic"},
             "integrator": {"method": "symplectic_euler", "dt_s": 5e-6}},
        )
    )  # fmt: skip
    L0, v0 = state.tL.copy(), state.tv.copy()
    run.step(model, state, 20000)
    assert state.in_c.sum() > 0
    np.testing.assert_array_equal(state.tL, L0)
    np.testing.assert_array_equal(state.tv, v0)


def test_gripper_latches_and_holds_conserving_momentum() -> None:
    """Reference: the gripper model's definition (a corner touching slower than the
    limit bonds to the target) and conservation of momentum (the bond force acts on the
    module and, reversed, on the target at the same point). Module 2 flies at 2 m/s into
    the −y face of a still target, latches, and is still on the face 0.2 s later."""
    model, state = compile_scene(
        load_scene(
            "capture-still",
            {
                "horizon_s": 0.3,
                "initial": {"hub_position_I_m": [1.775, -0.9, 1.025], "velocity_I_m_s": [0, 2, 0]},
            },
        )
    )
    p0, h0 = run.momentum(model, state)
    run.step(model, state, round(0.3 / model.dt_s))
    assert state.latch[1, 0] == 1.0 and state.latch[0, 0] == 0.0
    p1, h1 = run.momentum(model, state)
    scale = model.mass.sum() * 2.0
    np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-11 * scale)
    np.testing.assert_allclose(h1, h0, rtol=0, atol=1e-10 * max(np.abs(h0).max(), scale))
    face_gap = -0.575 - (state.x[model.n_nodes + 1, 1] - state.tr[1])  # module centre in front
    assert 0.0 < face_gap < 0.1
