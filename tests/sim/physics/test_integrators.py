"""Integrators: conservation on `tether-free`, measured convergence order, step limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.physics import run
from sim.physics.compile import StepLimitError, compile_scene
from sim.scenes import load_scene

# all segments stay taut over this horizon (smooth dynamics: the orders are measurable)
SMOOTH = {"horizon_s": 3e-4, "initial": {"perturbation_m_s": 0.01, "extension": 1.002}}


def _final(method: str, dt: float, **extra):
    model, state = compile_scene(
        load_scene("tether-free", {**SMOOTH, **extra, "integrator": {"method": method, "dt_s": dt}})
    )
    run.step(model, state, round(model.horizon_s / dt))
    return model, state


def test_tether_free_conserves_momentum_and_energy() -> None:
    """Reference: conservation laws (no external force, damping off). Symplectic Euler
    conserves linear and angular momentum exactly (central pair forces, impulses at the
    old positions) and keeps the energy error bounded at O(h)."""
    model, state = compile_scene(load_scene("tether-free", {"horizon_s": 0.01}))
    p0, h0 = run.momentum(model, state)
    e0 = run.energy(model, state).sum()
    res = run.simulate(model, state, samples=20)
    p1, h1 = run.momentum(model, state)
    e = res.energy.sum(axis=1)
    assert np.all(np.abs(p1 - p0) <= 1e-12 * np.abs(p0).max())
    assert np.all(np.abs(h1 - h0) <= 1e-10 * np.abs(h0).max())
    assert np.max(np.abs(e - e0)) / e0 < 1e-5


def _order(method: str, dts: list[float], ref_dt: float, points: str) -> float:
    _, ref = _final("rk4", ref_dt)
    errs = []
    for dt in dts:
        m, s = _final(method, dt)
        sel = slice(m.n_nodes, None) if points == "modules" else slice(None)
        errs.append(np.abs(s.x[sel] - ref.x[sel]).max())
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    return float(slope)


@pytest.mark.parametrize(
    ("method", "dts", "order", "points"),
    [
        ("symplectic_euler", [4e-6, 2e-6, 1e-6], 1.0, "modules"),
        ("implicit_euler", [4e-6, 2e-6, 1e-6], 1.0, "modules"),
        ("rk4", [6e-6, 3e-6, 1.5e-6], 4.0, "all"),
    ],
)
def test_measured_convergence_order(
    method: str, dts: list[float], order: float, points: str
) -> None:
    """Reference: a converged RK4 run (h = 1e-7 s) of the same smooth (all-taut) scene;
    the slope of the position error at the horizon on log–log axes matches each method's
    theory (±0.3). First-order methods: module positions (their error is the smooth O(h)
    one; unresolved tether modes that implicit Euler damps add an O(1)-in-h part to node
    errors). RK4: all points (the modules' RK4 error is at rounding level)."""
    measured = _order(method, dts, 1e-7, points)
    tol = 0.3
    assert abs(measured - order) < tol, f"{method}: measured order {measured:.2f}"


def test_implicit_euler_energy_error_is_first_order() -> None:
    """Reference: theory — backward Euler dissipates energy at O(h) (damping off here)."""
    drops = []
    for dt in (4e-6, 2e-6):
        model, state = compile_scene(
            load_scene(
                "tether-free", {**SMOOTH, "integrator": {"method": "implicit_euler", "dt_s": dt}}
            )
        )
        e0 = run.energy(model, state).sum()
        run.step(model, state, round(model.horizon_s / dt))
        drops.append(e0 - run.energy(model, state).sum())
    assert drops[0] > 0 and drops[1] > 0
    assert 1.5 < drops[0] / drops[1] < 2.6


def test_step_above_limit_is_refused_with_the_limit() -> None:
    """Reference: the model's computed limit 2(√(1+ζ²) − ζ)/ω_max (stability module)."""
    model, _ = compile_scene(load_scene("tether-snap"))
    limit = model.report.limits["symplectic_euler"]
    omega = model.report.limits["tether_omega_max_rad_s"]
    zeta = model.report.limits["tether_mode_zeta"]
    assert limit <= 2 * (math.sqrt(1 + zeta**2) - zeta) / omega * (1 + 1e-12)
    with pytest.raises(StepLimitError) as err:
        compile_scene(load_scene("tether-snap", {"integrator": {"dt_s": 2 * limit}}))
    assert f"{limit:.6g}" in str(err.value)
    assert "integrator.dt_s" in str(err.value)
    sub, _ = compile_scene(
        load_scene("tether-snap", {"integrator": {"dt_s": 2.5 * limit, "substep": True}})
    )
    assert sub.report.substeps == 3 and sub.dt_s <= limit


def test_computed_limit_is_the_real_stability_edge() -> None:
    """Reference: the computed limit itself — 0.9× the limit runs the smooth scene
    stably, 1.3× the limit (forced past the refusal) blows up and is caught as NaN or a
    strain guard, never a silent NaN."""
    model, _ = compile_scene(load_scene("tether-free", SMOOTH))
    lim = model.report.limits["symplectic_euler"]
    for factor, stable in ((0.9, True), (1.3, False)):
        m, s = compile_scene(
            load_scene(
                "tether-free",
                {
                    **SMOOTH,
                    "horizon_s": 0.003,
                    "integrator": {"dt_s": factor * lim, "substep": True},
                },
            )
        )
        m = m.__class__(
            **{**{f: getattr(m, f) for f in m.__dataclass_fields__}, "dt_s": factor * lim}
        )
        if stable:
            run.step(m, s, round(0.003 / m.dt_s))
            assert np.isfinite(s.x).all()
        else:
            with pytest.raises(run.PhysicsGuardError) as err:
                run.step(m, s, round(0.003 / m.dt_s))
            assert err.value.cause in ("nan", "strain")
