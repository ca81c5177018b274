"""Work–precision benchmark (``bolas sim bench``): run time against error per integrator.

For ``tether-snap`` and ``capture-spin``, each integrator at several steps. Error = the
largest module-position error at the horizon against a converged reference: the IMEX
symplectic Euler at a much smaller step. The reference's own noise floor is estimated
as the module-position distance between it and the same method at twice its step (for a
first-order method about the reference's own error; in a chaotic run it is the
sensitivity itself). Energy error = |E(T) − E_ref(T)| / E(0). Wall time excludes
compilation (kernels warmed first) and is measured on one core.

Chaos floor: the same method at the noise-floor step, started once more with every tether
node moved by ``FLOOR_EPS_M`` (1e-14 m, tens of ulp of a metre-sized coordinate) along
its own random direction; the largest module-position difference at the horizon is how far
double-precision round-off alone moves the answer. No integrator can be closer to the
truth than that, so a goal below the floor is ill-posed and the result says so. Each
row also carries ``error_at_m``: the error at earlier checkpoints (where the floor is
still small), and ``latched``: how many modules ended latched (the outcome, compared with
the reference's).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from sim.physics import run
from sim.physics.compile import StepLimitError, compile_scene
from sim.scenes import load_scene

FLOOR_EPS_M = 1e-14
GOAL_ERROR_M = 1e-3

PLAN: dict[str, dict[str, Any]] = {
    "tether-snap": {
        "horizon_s": 0.5,
        "quick_horizon_s": 0.02,
        "ref_dt": 5e-7,
        "checkpoints_s": [0.1, 0.25],
        "quick_checkpoints_s": [0.01],
        "steps": {
            "symplectic_euler": [7e-6, 5e-6, 2.5e-6],
            "implicit_euler": [4e-5, 2e-5, 1e-5, 5e-6],
            "rk4": [1.5e-5, 8e-6, 4e-6],
        },
    },
    "capture-spin": {
        "horizon_s": 3.0,
        "quick_horizon_s": 0.1,
        "ref_dt": 1e-6,
        "checkpoints_s": [0.1, 0.25, 0.5, 1.0],
        "quick_checkpoints_s": [0.05],
        "steps": {
            "symplectic_euler": [7e-6, 5e-6, 2.5e-6],
            "implicit_euler": [2e-5, 1e-5, 5e-6],
            "rk4": [4e-6],
        },
    },
}


def _run(
    scene: str, method: str, dt: float, horizon: float, checkpoints: list[float], eps: float = 0.0
) -> dict[str, Any]:
    """One timed run; module positions (M, 3) at each checkpoint (s) and at the horizon.

    ``eps`` (m): every tether node's initial position moved by eps, each along its own
    random (seeded) unit direction, for the chaos floor."""
    overrides = {"horizon_s": horizon, "integrator": {"method": method, "dt_s": dt}}
    try:
        model, state = compile_scene(load_scene(scene, overrides))
    except StepLimitError as error:
        return {"refused": str(error)}
    if eps:
        d = np.random.default_rng(7).normal(size=(model.n_nodes, 3))
        state.x[: model.n_nodes] += eps * d / np.linalg.norm(d, axis=1, keepdims=True)
    e0 = float(run.energy(model, state).sum())
    run.warm_up(model, state)
    n = round(horizon / model.dt_s)
    # checkpoint t (s) -> its step: the nearest step, as for the horizon
    marks = {t: round(t / model.dt_s) for t in checkpoints if t < horizon}
    marks[horizon] = n
    at: dict[float, np.ndarray] = {}
    done = 0
    stop = None
    t0 = time.perf_counter()
    try:
        for t, mark in sorted(marks.items(), key=lambda item: item[1]):
            run.step(model, state, mark - done)
            done = mark
            at[t] = state.x[model.n_nodes :].copy()
    except run.PhysicsGuardError as error:
        stop = str(error)
    wall = time.perf_counter() - t0
    return {
        "wall_s": wall,
        "steps": n,
        "us_per_step": 1e6 * wall / n,
        "modules": state.x[model.n_nodes :].copy(),
        "modules_at": at,
        "latched": int(state.latch[:, 0].sum()),
        "energy_j": float(run.energy(model, state).sum()),
        "energy0_j": e0,
        "stopped": stop,
    }


def _errors_at(r: dict[str, Any], ref: dict[str, Any], horizon: float) -> dict[str, float]:
    """Largest module-position difference (m) at each checkpoint both runs reached."""
    return {
        f"{t:g}": float(np.abs(r["modules_at"][t] - ref["modules_at"][t]).max())
        for t in sorted(ref["modules_at"])
        if t in r["modules_at"] and t < horizon
    }


def work_precision(quick: bool = False) -> dict[str, Any]:
    """Rows of (scene, integrator, dt, wall, error) plus the reference and goal check
    (the plot of the rows: ``sim.viz.plots.work_precision``, drawn by ``bolas sim bench``)."""
    rows: list[dict[str, Any]] = []
    refs: dict[str, Any] = {}
    for scene, plan in PLAN.items():
        horizon = plan["quick_horizon_s"] if quick else plan["horizon_s"]
        checks = plan["quick_checkpoints_s"] if quick else plan["checkpoints_s"]
        ref_dt = plan["ref_dt"] * (2 if quick else 1)
        ref = _run(scene, "symplectic_euler", ref_dt, horizon, checks)
        ref2 = _run(scene, "symplectic_euler", 2 * ref_dt, horizon, checks)
        ref2_eps = _run(scene, "symplectic_euler", 2 * ref_dt, horizon, checks, FLOOR_EPS_M)
        floor = float(np.abs(ref2["modules"] - ref["modules"]).max())
        chaos = float(np.abs(ref2_eps["modules"] - ref2["modules"]).max())
        refs[scene] = {
            "method": "symplectic_euler",
            "dt_s": ref_dt,
            "horizon_s": horizon,
            "wall_s": ref["wall_s"],
            "noise_floor_m": floor,
            "noise_floor_definition": "max module-position difference, reference vs 2x its step",
            "chaos_floor_m": chaos,
            "chaos_floor_at_m": _errors_at(ref2_eps, ref2, horizon),
            "chaos_floor_definition": (
                f"max module-position difference at 2x the reference step between the "
                f"unperturbed start and every tether node moved by {FLOOR_EPS_M:g} m"
            ),
            "latched": ref["latched"],
            "stopped": ref["stopped"],
        }
        for method, dts in plan["steps"].items():
            for dt in dts:
                r = _run(scene, method, dt, horizon, checks)
                row: dict[str, Any] = {"scene": scene, "integrator": method, "dt_s": dt}
                if "refused" in r:
                    row["refused"] = r["refused"]
                else:
                    row.update(
                        wall_s=r["wall_s"],
                        us_per_step=r["us_per_step"],
                        error_m=float(np.abs(r["modules"] - ref["modules"]).max()),
                        error_at_m=_errors_at(r, ref, horizon),
                        latched=r["latched"],
                        same_outcome=r["latched"] == ref["latched"],
                        energy_error=abs(r["energy_j"] - ref["energy_j"]) / abs(r["energy0_j"]),
                        stopped=r["stopped"],
                    )
                rows.append(row)
    result: dict[str, Any] = {"reference": refs, "rows": rows}
    spin = [r for r in rows if r["scene"] == "capture-spin" and "error_m" in r and not r["stopped"]]
    within = [r for r in spin if r["error_m"] <= GOAL_ERROR_M]
    best = min(within, key=lambda r: r["wall_s"]) if within else None
    spin_floor = refs["capture-spin"]["chaos_floor_m"]
    result["goal"] = {
        "target": "capture-spin 3 s at <= 1 mm module-position error in <= 3 s wall, one core",
        "quick": quick,
        "best_within_1mm": best,
        "met": bool(best is not None and best["wall_s"] <= 3.0 and not quick),
        "chaos_floor_m": spin_floor,
        "ill_posed": bool(spin_floor > GOAL_ERROR_M),
        "fastest_same_outcome": min(
            (r for r in spin if r["same_outcome"]), key=lambda r: r["wall_s"], default=None
        ),
    }
    return result
