"""Short-horizon accuracy (SPEC.md §3.8, 1): positions at t = 0.2 s against a reference
computed by a different method and shown converged.

Reference: Richardson extrapolation of a first-order integrator (default the
tree-implicit Euler), R(h) = 2 x(h/2) − x(h), a second-order method built on a different
base integrator than the candidate (the IMEX symplectic Euler). It is refined by halving
h until two successive R agree to ``tol_m`` (1e-5 m) in every node and module position
— the evidence (each halving's difference) is returned with it; if the halvings run out
first it says so (``converged`` False) and nothing is judged against it.

Error: the largest |x_candidate − x_reference| over all points (nodes and modules) at the
horizon. Order: the slope of log error against log step over the candidate's steps.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sim.accuracy import plant

HORIZON_S = 0.2
GOAL_M = 1e-3
CONVERGED_M = 1e-5


def positions_at(
    scene: str, overrides: dict[str, Any], method: str, dt_s: float, t_s: float
) -> np.ndarray:
    """Point positions (P, 3) at ``t_s`` (nodes then modules), or raise ``GuardError``."""
    over = plant.merge(
        overrides, {"horizon_s": t_s, "integrator": {"method": method, "dt_s": dt_s}}
    )
    model, state = plant.compile_run(scene, over)
    if abs(round(t_s / model.dt_s) * model.dt_s - t_s) > 1e-9 * t_s:
        raise ValueError(f"horizon {t_s} s is not a whole number of steps of {model.dt_s} s")
    from sim.physics import run

    plant.advance(model, state, t_s, run.new_stats(model))
    return state.x.copy()


def reference(
    scene: str,
    overrides: dict[str, Any],
    method: str = "implicit_euler",
    dt0_s: float = 1e-5,
    t_s: float = HORIZON_S,
    tol_m: float = CONVERGED_M,
    halvings: int = 5,
) -> dict[str, Any]:
    """Richardson-extrapolated ``method`` refined until successive values agree to
    ``tol_m``. Returns x (P, 3), the differences of successive halvings (m), the finest
    base step, and ``converged``."""
    h = dt0_s
    x_h = positions_at(scene, overrides, method, h, t_s)
    x_h2 = positions_at(scene, overrides, method, h / 2, t_s)
    r_prev = 2.0 * x_h2 - x_h
    diffs: list[float] = []
    for _ in range(halvings):
        h /= 2
        x_h, x_h2 = x_h2, positions_at(scene, overrides, method, h / 2, t_s)
        r = 2.0 * x_h2 - x_h
        diffs.append(float(np.abs(r - r_prev).max()))
        r_prev = r
        if diffs[-1] <= tol_m:
            break
    return {
        "x": r_prev,
        "method": f"Richardson-extrapolated {method}",
        "finest_dt_s": h / 2,
        "halving_differences_m": diffs,
        "converged": bool(diffs and diffs[-1] <= tol_m),
        "tol_m": tol_m,
        "t_s": t_s,
    }


def error_m(x: np.ndarray, ref: dict[str, Any]) -> float:
    """Largest point-position error (m) against a converged reference."""
    if not ref["converged"]:
        raise ValueError(
            f"reference not converged: halvings differ by {ref['halving_differences_m']} m, "
            f"need <= {ref['tol_m']} m"
        )
    return float(np.abs(x - ref["x"]).max())


def order(dts_s: list[float], errors_m: list[float]) -> float:
    """Least-squares slope of log(error) against log(dt)."""
    if len(dts_s) < 2 or min(errors_m) <= 0.0:
        raise ValueError("need at least two steps with a non-zero error")
    a = np.vstack([np.log(dts_s), np.ones(len(dts_s))]).T
    slope, _ = np.linalg.lstsq(a, np.log(errors_m), rcond=None)[0]
    return float(slope)


def measure(
    scene: str,
    overrides: dict[str, Any],
    method: str,
    dts_s: list[float],
    ref: dict[str, Any],
) -> dict[str, Any]:
    """Error at the reference's time for each step of ``method`` and the fitted order."""
    errs = [error_m(positions_at(scene, overrides, method, dt, ref["t_s"]), ref) for dt in dts_s]
    p = order(dts_s, errs) if len(dts_s) > 1 else math.nan
    return {"method": method, "dt_s": dts_s, "error_m": errs, "order": p}
