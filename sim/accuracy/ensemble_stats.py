"""The §3.8 ensemble pass rule: candidate ensemble against a reference ensemble.

- capture rate (a proportion): the two Wilson 95 % score intervals must overlap;
- every continuous statistic: |mean_c − mean_r| ≤ 2 sqrt(s_c²/K_c + s_r²/K_r) + floor,
  ``floor`` its round-off spread (the spread over members started 1e-12 m apart), and a
  two-sample Kolmogorov–Smirnov test must give p ≥ 0.05 / (number of statistics).

Statistics are columns of a (K, S) array, one row per member; NaN marks "did not happen"
(e.g. a module that never latched) and is compared as its own outcome: the fraction of
NaN must pass the Wilson rule, the finite values the continuous rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats as sps

Z95 = 1.959963984540054  # two-sided 95 % normal quantile
ALPHA = 0.05


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (successes of n trials)."""
    if n <= 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n and n > 0, got {successes} of {n}")
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def rates_agree(succ_c: int, n_c: int, succ_r: int, n_r: int) -> dict[str, Any]:
    """Wilson 95 % intervals of two rates and whether they overlap."""
    ic, ir = wilson_interval(succ_c, n_c), wilson_interval(succ_r, n_r)
    return {
        "candidate": succ_c / n_c,
        "reference": succ_r / n_r,
        "candidate_interval": ic,
        "reference_interval": ir,
        "pass": bool(ic[0] <= ir[1] and ir[0] <= ic[1]),
    }


def means_agree(c: np.ndarray, r: np.ndarray, floor: float, n_stats: int) -> dict[str, Any]:
    """Difference-of-means rule with round-off floor, and the KS test (1-D samples)."""
    c, r = np.asarray(c, float), np.asarray(r, float)
    if len(c) < 2 or len(r) < 2:
        raise ValueError("each ensemble needs at least 2 finite values of a statistic")
    diff = abs(float(c.mean() - r.mean()))
    bound = 2.0 * math.sqrt(c.var(ddof=1) / len(c) + r.var(ddof=1) / len(r)) + floor
    ks = sps.ks_2samp(c, r)
    p_min = ALPHA / n_stats
    # identical samples (e.g. a statistic the dispersion does not move) give p = 1
    return {
        "mean_candidate": float(c.mean()),
        "mean_reference": float(r.mean()),
        "difference": diff,
        "bound": bound,
        "floor": floor,
        "means_pass": bool(diff <= bound),
        "ks_p": float(ks.pvalue),
        "ks_p_min": p_min,
        "ks_pass": bool(ks.pvalue >= p_min),
        "pass": bool(diff <= bound and ks.pvalue >= p_min),
    }


@dataclass(frozen=True)
class Ensemble:
    """Per-member statistics: ``values`` (K, S), column names ``names``, ``captured`` (K,)
    booleans, ``seeds`` (K,) the dispersion seeds."""

    names: tuple[str, ...]
    values: np.ndarray
    captured: np.ndarray
    seeds: tuple[int, ...]


def compare(cand: Ensemble, ref: Ensemble, floors: dict[str, float]) -> dict[str, Any]:
    """The §3.8 verdict per statistic and overall. ``floors``: round-off floor per name
    (missing: 0)."""
    if cand.names != ref.names:
        raise ValueError(f"statistics differ: {cand.names} vs {ref.names}")
    n_stats = len(cand.names) + 1  # + the capture rate
    out: dict[str, Any] = {
        "captured": rates_agree(
            int(cand.captured.sum()), len(cand.captured), int(ref.captured.sum()), len(ref.captured)
        )
    }
    for j, name in enumerate(cand.names):
        c, r = cand.values[:, j], ref.values[:, j]
        fc, fr = np.isfinite(c), np.isfinite(r)
        row: dict[str, Any] = {}
        if not (fc.all() and fr.all()):
            row["happened"] = rates_agree(int(fc.sum()), len(c), int(fr.sum()), len(r))
        if fc.sum() >= 2 and fr.sum() >= 2:
            row.update(means_agree(c[fc], r[fr], floors.get(name, 0.0), n_stats))
            row["pass"] = row["pass"] and row.get("happened", {"pass": True})["pass"]
        else:
            row["pass"] = bool(row.get("happened", {"pass": fc.sum() == fr.sum()})["pass"])
        out[name] = row
    out["pass"] = all(v["pass"] for v in out.values())
    out["failed"] = [k for k, v in out.items() if isinstance(v, dict) and not v["pass"]]
    return out
