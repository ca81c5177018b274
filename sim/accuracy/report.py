"""The §3.8 rows of ``bolas sim bench --accuracy``: per integrator × step, wall time, error
at 0.2 s against a converged reference of a different method, measured order on the
monotone-friction variant, energy error with every dissipation off, and (``members`` ≥ 2)
the ensemble verdict per statistic against the reference configuration's ensemble.

Scenes break the mirror symmetry about x: capture-spin with the first arm at 80°.
Goals (``ok``): error ≤ 1 mm at 0.2 s for at least one step of every integrator, order ≥
theory − 0.3, energy within 1e-3 (symplectic Euler), every ensemble statistic passing.
"""

from __future__ import annotations

import time
from typing import Any

from sim.accuracy import conservation, short_horizon
from sim.accuracy.ensemble_stats import compare
from sim.accuracy.members import EnsemblePlan, roundoff_floors, run_ensemble

SCENE = "capture-spin"
ASYMMETRIC = {"initial": {"arm_angle0_deg": 80.0}}
MONOTONE = {**ASYMMETRIC, "contact": {"mu_static": 0.5}}  # μs = μd
STEPS = {
    "symplectic_euler": [4e-6, 2e-6, 1e-6],
    "implicit_euler": [2e-5, 1e-5, 5e-6],
}
THEORY_ORDER = {"symplectic_euler": 1.0, "implicit_euler": 1.0}
REF_METHOD, REF_DT0_S, REF_HALVINGS = "implicit_euler", 1e-5, 5
ENSEMBLE_REF = {"integrator": {"method": "symplectic_euler", "dt_s": 1e-6}}


def _timed_positions(over: dict[str, Any], method: str, dt: float, t_s: float):
    t0 = time.perf_counter()
    x = short_horizon.positions_at(SCENE, over, method, dt, t_s)
    return x, time.perf_counter() - t0


def _rows(ref: dict[str, Any], mono_ref: dict[str, Any], t_s: float) -> list[dict[str, Any]]:
    """One row per integrator × step; errors and orders only against converged references
    (None otherwise: the reference's halving differences say why)."""
    rows = []
    for method, dts in STEPS.items():
        mono: dict[str, Any] = {"error_m": [None] * len(dts), "order": None}
        if mono_ref["converged"]:
            mono = short_horizon.measure(SCENE, MONOTONE, method, dts, mono_ref)
        for dt, mono_err in zip(dts, mono["error_m"], strict=True):
            x, wall = _timed_positions(ASYMMETRIC, method, dt, t_s)
            err = short_horizon.error_m(x, ref) if ref["converged"] else None
            order = mono["order"]
            rows.append(
                {
                    "integrator": method,
                    "dt_s": dt,
                    "wall_s_to_0.2s": wall,
                    "error_at_0.2s_m": err,
                    "error_monotone_m": mono_err,
                    "order_monotone": order,
                    "order_ok": order is not None and order >= THEORY_ORDER[method] - 0.3,
                }
            )
    return rows


def _energy(method: str, dt: float) -> dict[str, Any]:
    return conservation.drift(
        "capture-still", {"integrator": {"method": method, "dt_s": dt}}, 0.225, 5e-3
    )


def accuracy(members: int = 0, t_s: float = short_horizon.HORIZON_S) -> dict[str, Any]:
    """All §3.8 rows and the verdict (see the module docstring)."""
    ref = short_horizon.reference(
        SCENE, ASYMMETRIC, REF_METHOD, REF_DT0_S, t_s, halvings=REF_HALVINGS
    )
    mono_ref = short_horizon.reference(
        SCENE, MONOTONE, REF_METHOD, REF_DT0_S, t_s, halvings=REF_HALVINGS
    )
    rows = _rows(ref, mono_ref, t_s)
    for row in rows:
        row["energy"] = _energy(row["integrator"], row["dt_s"])
    out: dict[str, Any] = {
        "scene": f"{SCENE}, arm_angle0_deg = 80 (mirror symmetry broken)",
        "reference": {k: v for k, v in ref.items() if k != "x"},
        "reference_monotone": {k: v for k, v in mono_ref.items() if k != "x"},
        "rows": rows,
    }
    if members >= 2:
        out["ensemble"] = _ensembles(rows, members)
    out["ok"] = _verdict(out)
    return out


def _ensembles(rows: list[dict[str, Any]], members: int) -> dict[str, Any]:
    seeds = list(range(members))
    plan = EnsemblePlan(SCENE, {**ASYMMETRIC, **ENSEMBLE_REF}, horizon_s=3.0)
    ref = run_ensemble(plan, seeds)
    floors = roundoff_floors(plan, seeds[:2])
    verdicts = {}
    for row in rows:
        integ = {"integrator": {"method": row["integrator"], "dt_s": row["dt_s"]}}
        cand = EnsemblePlan(SCENE, {**ASYMMETRIC, **integ}, horizon_s=3.0)
        t0 = time.perf_counter()
        ens = run_ensemble(cand, [s + 1000 for s in seeds])
        v = compare(ens, ref, floors)
        row["wall_s_per_member"] = (time.perf_counter() - t0) / members
        row["ensemble_pass"] = {k: x["pass"] for k, x in v.items() if isinstance(x, dict)}
        verdicts[f"{row['integrator']}@{row['dt_s']:g}"] = v["pass"]
    return {"members": members, "seeds_reference": seeds, "floors": floors, "pass": verdicts}


def _verdict(out: dict[str, Any]) -> bool:
    rows = out["rows"]
    if not (out["reference"]["converged"] and out["reference_monotone"]["converged"]):
        return False
    within = all(
        any(r["error_at_0.2s_m"] <= short_horizon.GOAL_M for r in rows if r["integrator"] == m)
        for m in STEPS
    )
    orders = all(r["order_ok"] for r in rows)
    energy = all(
        r["energy"]["energy_max_rel"] <= 1e-3 for r in rows if r["integrator"] == "symplectic_euler"
    )
    ens = all(out.get("ensemble", {}).get("pass", {}).values())
    return bool(within and orders and energy and ens)
