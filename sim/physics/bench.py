"""Work–precision benchmark (``bolas sim bench``): run time against error per integrator.

For ``tether-snap`` and ``capture-spin``, each integrator at several steps. Error = the
largest module-position error at the horizon against a converged reference: the IMEX
symplectic Euler at a much smaller step. The reference's own noise floor is estimated
as the module-position distance between it and the same method at twice its step (for a
first-order method about the reference's own error; in a chaotic run it is the
sensitivity itself). Energy error = |E(T) − E_ref(T)| / E(0). Wall time excludes
compilation (kernels warmed first) and is measured on one core.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from sim.physics import run
from sim.physics.compile import StepLimitError, compile_scene
from sim.scenes import load_scene

PLAN = {
    "tether-snap": {
        "horizon_s": 0.5,
        "quick_horizon_s": 0.02,
        "ref_dt": 5e-7,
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
        "steps": {
            "symplectic_euler": [7e-6, 5e-6, 2.5e-6],
            "implicit_euler": [2e-5, 1e-5, 5e-6],
            "rk4": [4e-6],
        },
    },
}


def _run(scene: str, method: str, dt: float, horizon: float) -> dict[str, Any]:
    overrides = {"horizon_s": horizon, "integrator": {"method": method, "dt_s": dt}}
    try:
        model, state = compile_scene(load_scene(scene, overrides))
    except StepLimitError as error:
        return {"refused": str(error)}
    e0 = float(run.energy(model, state).sum())
    run.warm_up(model, state)
    n = round(horizon / model.dt_s)
    t0 = time.perf_counter()
    try:
        run.step(model, state, n)
        stop = None
    except run.PhysicsGuardError as error:
        stop = str(error)
    wall = time.perf_counter() - t0
    return {
        "wall_s": wall,
        "steps": n,
        "us_per_step": 1e6 * wall / n,
        "modules": state.x[model.n_nodes :].copy(),
        "energy_j": float(run.energy(model, state).sum()),
        "energy0_j": e0,
        "stopped": stop,
    }


def work_precision(out: Path | None = None, quick: bool = False) -> dict[str, Any]:
    """Rows of (scene, integrator, dt, wall, error) plus the reference and goal check."""
    rows: list[dict[str, Any]] = []
    refs: dict[str, Any] = {}
    for scene, plan in PLAN.items():
        horizon = plan["quick_horizon_s"] if quick else plan["horizon_s"]
        ref_dt = plan["ref_dt"] * (2 if quick else 1)
        ref = _run(scene, "symplectic_euler", ref_dt, horizon)
        ref2 = _run(scene, "symplectic_euler", 2 * ref_dt, horizon)
        floor = float(np.abs(ref2["modules"] - ref["modules"]).max())
        refs[scene] = {
            "method": "symplectic_euler",
            "dt_s": ref_dt,
            "horizon_s": horizon,
            "wall_s": ref["wall_s"],
            "noise_floor_m": floor,
            "noise_floor_definition": "max module-position difference, reference vs 2x its step",
            "stopped": ref["stopped"],
        }
        for method, dts in plan["steps"].items():
            for dt in dts:
                r = _run(scene, method, dt, horizon)
                row: dict[str, Any] = {"scene": scene, "integrator": method, "dt_s": dt}
                if "refused" in r:
                    row["refused"] = r["refused"]
                else:
                    row.update(
                        wall_s=r["wall_s"],
                        us_per_step=r["us_per_step"],
                        error_m=float(np.abs(r["modules"] - ref["modules"]).max()),
                        energy_error=abs(r["energy_j"] - ref["energy_j"]) / abs(r["energy0_j"]),
                        stopped=r["stopped"],
                    )
                rows.append(row)
    result: dict[str, Any] = {"reference": refs, "rows": rows}
    spin = [r for r in rows if r["scene"] == "capture-spin" and "error_m" in r and not r["stopped"]]
    within = [r for r in spin if r["error_m"] <= 1e-3]
    best = min(within, key=lambda r: r["wall_s"]) if within else None
    result["goal"] = {
        "target": "capture-spin 3 s at <= 1 mm module-position error in <= 3 s wall, one core",
        "quick": quick,
        "best_within_1mm": best,
        "met": bool(best is not None and best["wall_s"] <= 3.0 and not quick),
    }
    if out is not None:
        from sim.viz.plots import work_precision as plot

        result["plot"] = str(plot(rows, out, "work–precision (error vs wall time)"))
    return result
