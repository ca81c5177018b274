"""Tether segments: closed-form spring dynamics, pull-only, kernels vs numpy reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.physics import reference, run
from sim.physics.compile import compile_scene
from sim.scenes import load_scene
from sim.scenes.schema import Scene


def _two_node(zeta: float, stretch: float, method: str, dt: float):
    """Hub + one node + module, with the module so heavy and far that the hub–node
    segment is a free two-mass spring (the node–module segment is slack)."""
    scene = Scene.model_validate(
        {
            "name": "two-node",
            "horizon_s": 1e-3,
            "tether": {"arms": 1, "nodes_per_arm": 1, "damping_ratio": zeta, "arm_length_m": 0.1},
            "target": {"kind": "none"},
            "forces": {"drag": False, "tether_damping": zeta > 0},
            "initial": {"hub_position_I_m": [0, 0, 0], "velocity_I_m_s": [0, 0, 0]},
            "integrator": {"method": method, "dt_s": dt},
        }
    )
    model, state = compile_scene(scene)
    l0 = model.l0[1]
    state.x[1] = state.x[0] + np.array([0.0, 0.0, l0 * (1.0 + stretch)])
    state.x[2] = state.x[1] + np.array([0.0, 0.0, 0.5 * l0])  # module attachment: slack
    return model, state


def _closed_form(t, A, omega, zeta):
    """u(t) of ü + 2ζω u̇ + ω² u = 0, u(0) = A, u̇(0) = 0 (ζ < 1)."""
    wd = omega * math.sqrt(1.0 - zeta**2)
    c = zeta / math.sqrt(1.0 - zeta**2)
    return A * np.exp(-zeta * omega * t) * (np.cos(wd * t) + c * np.sin(wd * t))


@pytest.mark.parametrize("zeta", [0.0, 0.3])
def test_two_node_spring_matches_closed_form(zeta: float) -> None:
    """Reference: the damped oscillator u(t) (u = |r| − l0, ω² = k/m_red, c = d/m_red =
    2ζω) while the segment is taut — checks the frequency and the damping rate ζ."""
    model, state = _two_node(zeta, 1e-4, "rk4", 2e-8)
    m_red = model.mass[0] * model.mass[1] / (model.mass[0] + model.mass[1])
    omega = math.sqrt(model.k[1] / m_red)
    assert model.d[1] == pytest.approx(2 * zeta * math.sqrt(model.k[1] * m_red))
    A = 1e-4 * model.l0[1]
    wd = omega * math.sqrt(1 - zeta**2)
    t_slack = (
        (math.pi - math.atan(math.sqrt(1 - zeta**2) / zeta)) / wd if zeta else 0.5 * math.pi / omega
    )
    # compare while the closed-form tension k u + d u̇ is positive (the rope's clamp T ≥ 0
    # is inactive); the damped case reaches the clamp before u = 0
    tt = np.linspace(0, t_slack, 2001)
    uu = _closed_form(tt, A, omega, zeta)
    tension = model.k[1] * uu + model.d[1] * np.gradient(uu, tt)
    t_end = tt[np.argmax(tension <= 0)] if np.any(tension <= 0) else t_slack
    times = np.linspace(0, 0.95 * t_end, 10)[1:]
    u_sim, t_sim = [], []
    for t in times:
        n = round((t - state.t_s) / model.dt_s)
        run.step(model, state, n)
        u_sim.append(np.linalg.norm(state.x[1] - state.x[0]) - model.l0[1])
        t_sim.append(state.t_s)
    u_ref = _closed_form(np.array(t_sim), A, omega, zeta)
    np.testing.assert_allclose(u_sim, u_ref, rtol=0, atol=1e-4 * A)


def test_slack_segment_never_pushes() -> None:
    """Reference: SPEC §3.1 — T = 0 when |r| ≤ l0, whatever the relative velocity; when
    taut the force on the child end points toward the parent (pull only), random states."""
    model, state = compile_scene(
        Scene.model_validate({"name": "s", "target": {"kind": "none"}, "forces": {"drag": False},
                              "tether": {"nodes_per_arm": 5}})
    )  # fmt: skip
    rng = np.random.default_rng(1)
    for _ in range(50):
        s = state.copy()
        s.x = s.x + rng.normal(0, 0.02, s.x.shape)
        s.v = rng.normal(0, 30.0, s.v.shape)
        F, _, _, _ = run.forces(model, s)
        Fr, _ = reference.tether_forces(
            s.x, s.v, model.parent, model.l0, model.k, model.d, q=s.q, L=s.L, hw=s.hw,
            inertia_B=model.inertia_B, attach_B=model.attach_B,
        )  # fmt: skip
        np.testing.assert_allclose(F, Fr, rtol=1e-10, atol=1e-9 * np.abs(Fr).max())
        # a segment-by-segment check of the pull-only rule on the reference
        for i in range(1, model.n_nodes):
            r = s.x[i] - s.x[model.parent[i]]
            single = np.zeros_like(model.k)
            single[i] = model.k[i]
            d1 = np.zeros_like(model.d)
            d1[i] = model.d[i]
            Fi, _ = reference.tether_forces(s.x, s.v, model.parent, model.l0, single, d1)
            if np.linalg.norm(r) <= model.l0[i]:
                assert not np.any(Fi)
            else:
                assert Fi[i] @ r <= 0.0


def test_kernel_matches_reference_with_modules() -> None:
    """Reference: ``sim.physics.reference.tether_forces`` (numpy) — forces and module torques
    of the compiled kernel agree to rounding on random taut/slack states with spinning modules."""
    model, state = compile_scene(load_scene("tether-snap", {"tether": {"nodes_per_arm": 8}}))
    rng = np.random.default_rng(2)
    for _ in range(20):
        s = state.copy()
        s.x = s.x * 1.05 + rng.normal(0, 0.005, s.x.shape)
        s.v = rng.normal(0, 5.0, s.v.shape)
        s.L = rng.normal(0, 0.01, s.L.shape)
        F, tau, _, _ = run.forces(model, s)
        Fr, taur = reference.tether_forces(
            s.x, s.v, model.parent, model.l0, model.k, model.d, q=s.q, L=s.L, hw=s.hw,
            inertia_B=model.inertia_B, attach_B=model.attach_B,
        )  # fmt: skip
        np.testing.assert_allclose(F, Fr, rtol=1e-9, atol=1e-9 * np.abs(Fr).max())
        np.testing.assert_allclose(tau, taur, rtol=1e-9, atol=1e-9 * max(np.abs(taur).max(), 1e-12))


def test_compiled_stiffness_and_topology() -> None:
    """Reference: SPEC §3.1 k = E A / l0, 121 nodes = hub + 3 × 40, modules at the tips."""
    model, _ = compile_scene(load_scene("capture-spin"))
    A = math.pi * (1e-3) ** 2 / 4
    assert model.n_nodes == 121 and model.n_modules == 3 and model.n_points == 124
    assert model.k[1] == pytest.approx(25e9 * A / model.l0[1])
    assert model.l0[1] == pytest.approx(2.0 / 41)
    assert all(model.parent[i] < i for i in range(1, model.n_points))
    assert list(model.parent[model.n_nodes :]) == [40, 80, 120]
    tip_mass = model.mass[model.n_nodes]
    assert tip_mass == pytest.approx(1.3 + 0.5 * 1390 * A * model.l0[1])
    assert model.mass.sum() == pytest.approx(3 * 1.3 + 1390 * A * 2.0 * 3)
