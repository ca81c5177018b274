"""Run a compiled model over its horizon: chunks of compiled steps, guards, samples.

Guards (DESIGN.md "Errors"): a non-finite state, a segment strained beyond the tether's
break strain, a contact deeper than the scene's penetration bound (all checked every
step inside the kernels), or total mechanical energy growing by more than
``integrator.guard_energy_growth`` of its initial value (checked at every sample; off
when thrusters do work) stop the run with ``PhysicsGuardError`` naming the cause, the
time and the point.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sim.physics import capture as cap
from sim.physics.kernels import TARGET_DYNAMIC, TARGET_NONE, model_forces
from sim.physics.model import Data, Model
from sim.physics.steppers import energy_terms, run_steps

ENERGY_NAMES = ("kinetic", "rotational", "tether_elastic", "contact_elastic", "target_kinetic")


class PhysicsGuardError(RuntimeError):
    """The run stopped on a guard: ``cause`` (nan | strain | penetration | energy),
    ``t_s`` the time, ``point`` the point index (node i < N, else module), ``value``."""

    def __init__(self, cause: str, t_s: float, point: int, value: float, message: str) -> None:
        super().__init__(message)
        self.cause = cause
        self.t_s = t_s
        self.point = point
        self.value = value


def point_name(model: Model, i: int) -> str:
    if i < 0:
        return "—"
    if i < model.n_nodes:
        if i == 0:
            return "hub (node 0)"
        arm = (i - 1) // model.nodes_per_arm + 1
        return f"node {i} (arm {arm})"
    return f"module {i - model.n_nodes + 1} (point {i})"


def new_stats(model: Model) -> np.ndarray:
    """[max strain, its segment, max penetration, its point, failing point, break strain]."""
    st = np.zeros(6)
    st[0] = -np.inf
    st[1] = st[3] = st[4] = -1
    st[5] = model.break_strain
    return st


def step(model: Model, state: Data, nsteps: int, stats: np.ndarray | None = None) -> int:
    """Advance ``state`` in place by ``nsteps`` steps; raise ``PhysicsGuardError`` on a guard.
    Returns the steps done."""
    stats = new_stats(model) if stats is None else stats
    status, done = run_steps(model.method, nsteps, model.dt_s, model.kernel, state.kernel(), stats)
    t0 = state.t_s
    state.t_s = t0 + done * model.dt_s
    if status != 0:
        raise_guard(model, status, state.t_s, stats)
    return done


def raise_guard(model: Model, status: int, t_s: float, stats: np.ndarray) -> None:
    point = int(stats[4])
    where = point_name(model, point)
    if status == 1:
        raise PhysicsGuardError(
            "nan", t_s, point, float("nan"),
            f"non-finite state (NaN/inf) at t = {t_s:.6g} s, {where}",
        )  # fmt: skip
    if status == 2:
        raise PhysicsGuardError(
            "strain", t_s, point, float(stats[0]),
            f"strain {stats[0]:.4g} above the break strain {model.break_strain:.4g} at "
            f"t = {t_s:.6g} s, segment ending at {where}",
        )  # fmt: skip
    if status == 3:
        bound = model.contact.max_penetration
        raise PhysicsGuardError(
            "penetration", t_s, point, float(stats[2]),
            f"penetration {stats[2]:.4g} m above the bound {bound:.4g} m at t = {t_s:.6g} s, "
            f"{where}",
        )  # fmt: skip
    raise PhysicsGuardError("unknown", t_s, point, 0.0, f"unknown status {status} at {t_s}")


def energy(model: Model, state: Data) -> np.ndarray:
    """Energy terms (J), see ``ENERGY_NAMES``."""
    out = np.zeros(5)
    energy_terms(model.kernel, state.kernel(), out)
    return out


def momentum(model: Model, state: Data) -> tuple[np.ndarray, np.ndarray]:
    """Total linear momentum (kg m/s) and angular momentum about the origin (kg m²/s), I:
    points, module spins (wheels included) and, for a dynamic target, the target."""
    p = (model.mass[:, None] * state.v).sum(axis=0)
    h = np.cross(state.x, model.mass[:, None] * state.v).sum(axis=0) + state.L.sum(axis=0)
    if model.target_kind == TARGET_DYNAMIC:
        p = p + model.target_mass * state.tv
        h = h + np.cross(state.tr, model.target_mass * state.tv) + state.tL
    return p, h


def warm_up(model: Model, state: Data) -> None:
    """Compile (or load from cache) the kernels on a throw-away copy of the state."""
    scratch = state.copy()
    run_steps(model.method, 1, model.dt_s, model.kernel, scratch.kernel(), new_stats(model))
    energy(model, scratch)


@dataclass
class RunResult:
    model: Model
    state: Data
    t: np.ndarray  # (S,) sample times
    x: np.ndarray  # (S, P, 3) point positions
    tr: np.ndarray  # (S, 3)
    tq: np.ndarray  # (S, 4)
    energy: np.ndarray  # (S, 5)
    tension_max: np.ndarray  # (S,) N
    in_contact: np.ndarray  # (S,) nodes in contact
    wall_s: float
    steps: int
    stats: np.ndarray
    error: PhysicsGuardError | None = None
    summary: dict[str, Any] = field(default_factory=dict)


def tensions(model: Model, state: Data) -> np.ndarray:
    """Elastic tension (N) of every segment (index 0 unused, 0), pull-only."""
    from scipy.spatial.transform import Rotation

    end = state.x.copy()
    N = model.n_nodes
    end[N:] += Rotation.from_quat(state.q).apply(model.attach_B)
    r = end[1:] - state.x[model.parent[1:]]
    ln = np.linalg.norm(r, axis=1)
    t = np.zeros(model.n_points)
    t[1:] = np.maximum(model.k[1:] * (ln - model.l0[1:]), 0.0)
    return t


def simulate(
    model: Model, state: Data, samples: int = 200, raise_on_guard: bool = True
) -> RunResult:
    """Run ``state`` (modified in place) to the model's horizon, sampling ``samples`` times.

    On a guard: raises ``PhysicsGuardError`` when ``raise_on_guard``, else returns the
    result so far with ``error`` set.
    """
    warm_up(model, state)
    n_total = max(1, round(model.horizon_s / model.dt_s))
    chunk = max(1, n_total // max(1, samples - 1))
    stats = new_stats(model)
    ts, xs, trs, tqs, es, tmax, ncon = [], [], [], [], [], [], []

    def record() -> None:
        ts.append(state.t_s)
        xs.append(state.x.copy())
        trs.append(state.tr.copy())
        tqs.append(state.tq.copy())
        es.append(energy(model, state))
        tmax.append(float(tensions(model, state).max()))
        ncon.append(int(state.in_c.sum()))

    record()
    e0 = float(es[0].sum())
    guard_energy = not model.forces.thrust
    done_total = 0
    error: PhysicsGuardError | None = None
    wall = 0.0
    while done_total < n_total:
        n = min(chunk, n_total - done_total)
        t_start = time.perf_counter()
        try:
            done_total += step(model, state, n, stats)
        except PhysicsGuardError as err:
            wall += time.perf_counter() - t_start
            error = err
            break
        wall += time.perf_counter() - t_start
        record()
        e_now = float(es[-1].sum())
        if guard_energy and e_now - e0 > model.guard_energy_growth * max(abs(e0), 1e-12):
            error = PhysicsGuardError(
                "energy", state.t_s, -1, e_now,
                f"energy grew from {e0:.6g} J to {e_now:.6g} J (more than "
                f"{model.guard_energy_growth:.3g} of its initial value) by t = {state.t_s:.6g} s",
            )  # fmt: skip
            break
    result = RunResult(
        model=model,
        state=state,
        t=np.array(ts),
        x=np.array(xs),
        tr=np.array(trs),
        tq=np.array(tqs),
        energy=np.array(es),
        tension_max=np.array(tmax),
        in_contact=np.array(ncon),
        wall_s=wall,
        steps=done_total,
        stats=stats,
        error=error,
    )
    result.summary = summarize(result)
    if error is not None and raise_on_guard:
        raise error
    return result


def summarize(res: RunResult) -> dict[str, Any]:
    """The ``bolas sim run`` summary (JSON-able)."""
    m = res.model
    e_tot = res.energy.sum(axis=1)
    e0 = float(e_tot[0])
    captured = cap.evaluate(m, res) if m.target_kind != TARGET_NONE else None
    out: dict[str, Any] = {
        "scene": m.name,
        "captured": None if captured is None else captured["captured"],
        "sim_s": float(res.state.t_s),
        "wall_s": res.wall_s,
        "steps": res.steps,
        "integrator": m.report.method_name,
        "dt_s": m.dt_s,
        "requested_dt_s": m.report.requested_dt_s,
        "substeps": m.report.substeps,
        "step_limit_s": m.report.limits[m.report.method_name],
        "us_per_step": 1e6 * res.wall_s / max(res.steps, 1),
        "max_penetration_m": max(float(res.stats[2]), 0.0),
        "max_penetration_at": point_name(m, int(res.stats[3])),
        "max_strain": float(res.stats[0]),
        "max_strain_at": point_name(m, int(res.stats[1])),
        "energy": {
            "initial_j": e0,
            "final_j": float(e_tot[-1]),
            "min_j": float(e_tot.min()),
            "max_j": float(e_tot.max()),
            "max_rel_growth": float((e_tot.max() - e0) / max(abs(e0), 1e-300)),
            "final_terms_j": dict(zip(ENERGY_NAMES, map(float, res.energy[-1]), strict=True)),
        },
        "max_tension_n": float(res.tension_max.max()),
        "models_on": m.report.models_on,
        "left_out": m.report.left_out,
    }
    if captured is not None:
        out["capture"] = captured
    if res.error is not None:
        out["error"] = {
            "cause": res.error.cause,
            "t_s": res.error.t_s,
            "point": point_name(m, res.error.point),
            "message": str(res.error),
        }
    return out


def forces(
    model: Model, state: Data, explicit_contact_damping: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Forces (P, 3) and module torques (M, 3) on the plant and force/torque on the target,
    all in I, at ``state`` (no state change). The kernels' force evaluation, for tests."""
    P, M = model.n_points, model.n_modules
    F, tau, FT, tauT = np.zeros((P, 3)), np.zeros((M, 3)), np.zeros(3), np.zeros(3)
    s = state.copy()
    model_forces(model.kernel, s.kernel(), explicit_contact_damping, F, tau, FT, tauT,
                 new_stats(model))  # fmt: skip
    return F, tau, FT, tauT
