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
still small), ``latched`` and ``latch_times_s`` (each module's first latched sample, every
``LATCH_SAMPLE_S``), and ``same_outcome``: the same modules latched, each within
``latch_tolerance_s`` of the reference (twice the reference's own latch-time change at
twice its step). ``ok`` is the goal's verdict: ``bolas sim bench`` exits 1 when it is not
met.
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
LATCH_SAMPLE_S = 5e-4  # latch times are recorded at this resolution (s)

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
    every = max(1, round(LATCH_SAMPLE_S / model.dt_s))
    latch_t = np.full(model.n_modules, np.nan)
    wall = 0.0
    try:
        for t, mark in sorted(marks.items(), key=lambda item: item[1]):
            while done < mark:
                n_chunk = min(every, mark - done)
                t0 = time.perf_counter()
                run.step(model, state, n_chunk)
                wall += time.perf_counter() - t0
                done += n_chunk
                newly = np.isnan(latch_t) & (state.latch[:, 0] > 0)
                latch_t[newly] = done * model.dt_s
            at[t] = state.x[model.n_nodes :].copy()
    except run.PhysicsGuardError as error:
        stop = str(error)
    return {
        "wall_s": wall,
        "steps": n,
        "us_per_step": 1e6 * wall / n,
        "modules": state.x[model.n_nodes :].copy(),
        "modules_at": at,
        "latched": int(state.latch[:, 0].sum()),
        "latch_times_s": [None if np.isnan(t) else float(t) for t in latch_t],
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


def _outcome(r: dict[str, Any], ref: dict[str, Any], tol_s: float) -> dict[str, Any]:
    o = same_outcome(r, ref, tol_s)
    return {"same_outcome": o["same"], "latch_time_max_diff_s": o["latch_time_max_diff_s"]}


def latch_tolerance_s(ref: dict[str, Any], ref2: dict[str, Any]) -> float:
    """How far a latch time may be from the reference's and still be the same outcome:
    twice the reference's own step sensitivity (its latch times against the same method
    at twice its step), and at least two latch samples."""
    diffs = [
        abs(a - b)
        for a, b in zip(ref["latch_times_s"], ref2["latch_times_s"], strict=True)
        if a is not None and b is not None
    ]
    return max([2.0 * LATCH_SAMPLE_S, *(2.0 * d for d in diffs)])


def same_outcome(r: dict[str, Any], ref: dict[str, Any], tol_s: float) -> dict[str, Any]:
    """Same modules latched, each within ``tol_s`` of the reference's latch time."""
    pairs = list(zip(r["latch_times_s"], ref["latch_times_s"], strict=True))
    same_set = all((a is None) == (b is None) for a, b in pairs)
    diffs = [abs(a - b) for a, b in pairs if a is not None and b is not None]
    worst = max(diffs, default=0.0)
    return {"same": bool(same_set and worst <= tol_s), "latch_time_max_diff_s": worst}


def work_precision(quick: bool = False, accuracy: bool = False, members: int = 0) -> dict[str, Any]:
    """Rows of (scene, integrator, dt, wall, error) plus the reference and goal check;
    with ``accuracy`` also the SPEC §3.8 rows (``sim.accuracy.report``, ``members``
    ensemble members per configuration when ≥ 2), whose verdict then joins ``ok`` (the
    plot of the rows: ``sim.viz.plots.work_precision``, drawn by ``bolas sim bench``)."""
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
        tol_s = latch_tolerance_s(ref, ref2)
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
            "latch_times_s": ref["latch_times_s"],
            "latch_tolerance_s": tol_s,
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
                        latch_times_s=r["latch_times_s"],
                        **_outcome(r, ref, tol_s),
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
    result["ok"] = result["goal"]["met"]
    if accuracy:
        from sim.accuracy.report import accuracy as spec38

        result["accuracy"] = spec38(members)
        result["ok"] = bool(result["ok"] and result["accuracy"]["ok"])
    return result
