"""Guards: a failing run stops with a named cause, the time and the point."""

from __future__ import annotations

import numpy as np
import pytest

from sim.physics import run
from sim.physics.compile import compile_scene
from sim.scenes import load_scene


def test_nan_stops_with_cause_time_and_node() -> None:
    """Reference: the injected fault — a NaN velocity on node 17 is caught in the first
    step, naming the cause, the time (one step) and the node."""
    model, state = compile_scene(load_scene("tether-free"))
    state.v[17, 1] = np.nan
    with pytest.raises(run.PhysicsGuardError) as err:
        run.step(model, state, 100)
    assert err.value.cause == "nan"
    assert err.value.point in (16, 17, 18)
    assert err.value.t_s == pytest.approx(model.dt_s)
    assert "NaN" in str(err.value) and "node" in str(err.value)


def test_snap_beyond_break_strain_is_stopped() -> None:
    """Reference: energy balance — modules at 60 m/s outward would stretch a 2 m arm by
    v √(m/k) ≈ 0.7 m (strain ≈ 0.35), far past the 0.12 break strain."""
    model, state = compile_scene(
        load_scene("tether-snap", {"initial": {"radial_speed_m_s": 60.0, "perturbation_m_s": 0.0}})
    )
    with pytest.raises(run.PhysicsGuardError) as err:
        run.simulate(model, state, samples=10)
    assert err.value.cause == "strain"
    assert err.value.point >= 1 and "break strain" in str(err.value)
    assert 0 < err.value.t_s < model.horizon_s


def test_deep_penetration_is_stopped() -> None:
    """Reference: SPEC §3.2 — with the study's soft K = 500 N/m^1.5 the capture tension
    (≈ 100 N over an edge) needs δ = (T/K)^(2/3) ≈ 0.3 m > the 0.05 m bound."""
    model, state = compile_scene(
        load_scene("capture-spin", {"horizon_s": 0.5, "contact": {"node_stiffness": 500.0}})
    )
    res = run.simulate(model, state, samples=20, raise_on_guard=False)
    assert res.error is not None and res.error.cause == "penetration"
    assert res.summary["error"]["cause"] == "penetration"
    assert "node" in res.summary["error"]["point"] or "module" in res.summary["error"]["point"]


def test_energy_growth_guard() -> None:
    """Reference: the guard's definition — an energy injection (a velocity kick between
    chunks, like an unstable integrator would produce) beyond the allowed growth stops the
    run, naming 'energy'."""
    model, state = compile_scene(load_scene("tether-free", {"horizon_s": 0.002}))
    state.v[model.n_nodes :] *= 1.0  # warm
    e0 = run.energy(model, state).sum()
    assert e0 > 0
    import sim.physics.run as r

    original = r.step

    def kicking_step(m, s, n, stats=None):
        done = original(m, s, n, stats)
        s.v *= 1.05
        return done

    r.step = kicking_step
    try:
        with pytest.raises(run.PhysicsGuardError) as err:
            run.simulate(model, state, samples=20)
    finally:
        r.step = original
    assert err.value.cause == "energy"
