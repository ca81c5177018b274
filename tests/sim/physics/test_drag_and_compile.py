"""Aerodynamic drag (SPEC §3.4) and what the compiler leaves out."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.physics import reference, run
from sim.physics.compile import compile_scene
from sim.scenes import load_scene


def _drag_model(**extra):
    return compile_scene(
        load_scene(
            "tether-snap",
            {"forces": {"drag": True, "tether_elastic": False}, "tether": {"nodes_per_arm": 4},
             **extra},
        )
    )  # fmt: skip


def test_drag_on_straight_segment_matches_closed_form() -> None:
    """Reference: a straight tether moving perpendicular to itself at speed w through the
    air: each half-segment of length l/2 feels ½ ρ c_d (d l/2) w² — so an interior node
    (two half-segments) gets ρ c_d d l w² / 2, opposing the motion; motion along the tether
    gives zero drag."""
    model, state = _drag_model()
    rho = model.drag_factor * 4 / (1e-3 * 2.2)
    s = state.copy()
    s.v[:] = 0.0
    air = model.air_velocity_I  # the star is still: air moves at -v_orbit along x
    F, _, _, _ = run.forces(model, s)
    arm0 = model.arm_points(0)[1:-1]  # arm 0 lies along +z: perpendicular to the air flow
    w = np.linalg.norm(air)
    seg = np.linalg.norm(s.x[arm0[1]] - s.x[arm0[0]])  # actual segment length (slack star)
    expected = rho * 2.2 * 1e-3 * seg * w**2 / 2.0 * np.sign(air[0])  # pushed along the air
    interior = arm0[1:-1]
    np.testing.assert_allclose(F[interior, 0], np.full(len(interior), expected), rtol=1e-6)
    np.testing.assert_allclose(F[interior, 1:], 0.0, atol=1e-9 * abs(expected))
    # parallel motion: the arm along z moving along z feels nothing
    s2 = state.copy()
    s2.v[:] = 0.0
    m2, _ = _drag_model(atmosphere={"air_velocity_I_m_s": [0.0, 0.0, -7600.0]})
    F2, _, _, _ = run.forces(m2, s2)
    np.testing.assert_allclose(F2[interior], 0.0, atol=1e-12)


def test_drag_kernel_matches_reference() -> None:
    """Reference: ``sim.physics.reference.drag_forces`` (numpy, Aslanov–Ledkov form) on
    random node velocities and bent shapes (module points excluded)."""
    model, state = _drag_model()
    rho = model.drag_factor * 4 / (1e-3 * 2.2)
    rng = np.random.default_rng(3)
    N = model.n_nodes
    for _ in range(10):
        s = state.copy()
        s.x[:N] += rng.normal(0, 0.01, (N, 3))
        s.v[:] = rng.normal(0, 50.0, s.v.shape)
        F, _, _, _ = run.forces(model, s)
        x = s.x[:N]
        Fr = reference.drag_forces(
            x, s.v[:N], model.parent[:N], N, rho, 1e-3, 2.2, model.air_velocity_I
        )
        # nodes whose segments are all node–node (the arm tips also touch a module)
        tips = set(int(model.parent[i]) for i in range(N, model.n_points))
        inner = [i for i in range(N) if i not in tips]
        np.testing.assert_allclose(F[inner], Fr[inner], rtol=1e-9, atol=1e-15)


def test_drag_left_out_at_500_km_with_its_bound() -> None:
    """Reference: SPEC / issue estimate — drag on a tether node at 500 km ≈ 1e-9 N; over
    3 s its displacement bound ½ (F/m) T² is below the capture scene's 0.5 mm tolerance, so
    it is left out and reported with that bound."""
    model, _ = compile_scene(load_scene("capture-spin"))
    entry = next(e for e in model.report.left_out if e["model"] == "tether_drag")
    assert 1e-10 < entry["force_per_node_n"] < 1e-8
    m_node = model.mass[1]
    assert entry["error_bound_m"] == pytest.approx(
        0.5 * entry["force_per_node_n"] / m_node * 3.0**2, rel=1e-9
    )
    assert entry["error_bound_m"] < 5e-4 and "auto" in entry["reason"]
    assert model.drag_factor == 0.0 and "tether_drag" not in model.report.models_on
    # a tighter tolerance compiles it in
    tight, _ = compile_scene(load_scene("capture-spin", {"tolerance_m": 1e-7}))
    assert "tether_drag" in tight.report.models_on and tight.drag_factor > 0.0
    assert math.isclose(tight.drag_factor, entry["density_kg_m3"] * 1e-3 * 2.2 / 4)


def test_models_not_needed_are_not_compiled() -> None:
    """Reference: the scene — tether-free has no target, no damping, no thrust: none of
    those models is in the compiled flags, and each is reported as left out."""
    model, _ = compile_scene(load_scene("tether-free"))
    assert model.report.models_on == ["tether_elastic"]
    out = {e["model"] for e in model.report.left_out}
    assert {"tether_damping", "node_contact", "module_contact", "friction", "thrusters"} <= out
    assert not any(model.forces[1:])  # elastic is ForceModels field 0
