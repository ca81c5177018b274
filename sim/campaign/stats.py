"""Success rate with its Wilson score interval, and binned success (the envelope).

The Wilson score interval (Wilson 1927) for ``k`` successes in ``n`` trials at confidence
``1 - alpha``, with ``z`` the standard normal quantile ``Φ⁻¹(1 - alpha/2)``, is the closed
form

    centre = (p̂ + z²/2n) / (1 + z²/n),   half = z √(p̂(1-p̂)/n + z²/4n²) / (1 + z²/n)

(``p̂ = k/n``). It stays inside [0, 1] and is sensible at k = 0 or k = n, where the normal
(Wald) interval collapses. Computed here in closed form (``z`` from
``scipy.stats.norm.ppf``); the tests check it against ``scipy.stats.binomtest(...)
.proportion_ci(method="wilson")``.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Any

import numpy as np


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval (lo, hi) of the success probability; (0, 1) when ``n == 0``."""
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    if n < 0 or not 0 <= k <= max(n, 0):
        raise ValueError(f"need 0 <= k <= n, got k={k}, n={n}")
    if n == 0:
        return 0.0, 1.0
    from scipy.stats import norm

    z = float(norm.ppf(0.5 + confidence / 2.0))
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2.0 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denom
    # at k = 0 (k = n) the lower (upper) end is exactly 0 (1); rounding would leave ~1e-17
    lo = 0.0 if k == 0 else max(0.0, centre - half)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return lo, hi


def success_rate(records: list[dict[str, Any]], confidence: float = 0.95) -> dict[str, Any]:
    n = len(records)
    k = sum(1 for r in records if r["outcome"] == "captured")
    lo, hi = wilson_interval(k, n, confidence)
    return {
        "captured": k,
        "cases": n,
        "rate": k / n if n else None,
        "ci": [lo, hi],
        "confidence": confidence,
        "method": "Wilson score interval (closed form, z from scipy.stats.norm)",
    }


def cause_label(record: dict[str, Any]) -> str:
    """``captured``, ``not captured: no wrap``, ``guard: strain``, ``exception: KeyError``…"""
    outcome = record["outcome"]
    label = outcome.replace("_", " ")
    cause = record.get("cause")
    return f"{label}: {cause}" if cause and outcome != "captured" else label


def failure_causes(records: list[dict[str, Any]]) -> dict[str, int]:
    """Count of every failure label, most frequent first (captured cases left out)."""
    counts = Counter(cause_label(r) for r in records if r["outcome"] != "captured")
    return dict(sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])))


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def envelope(
    records: list[dict[str, Any]], name: str, bins: int = 10, confidence: float = 0.95
) -> list[dict[str, Any]]:
    """Success rate of the cases binned by the value of parameter ``name``.

    Numbers with more than ``bins`` distinct values: ``bins`` equal-width bins over the
    sampled range (the last bin closed); otherwise one bin per distinct value (grids,
    choices). Each bin: ``lo``/``hi`` (or ``value``), ``cases``, ``captured``, ``rate``,
    ``ci`` (Wilson)."""
    values = [r["params"].get(name) for r in records]
    ok = [r["outcome"] == "captured" for r in records]
    rows: list[dict[str, Any]] = []
    numeric = all(_is_number(v) for v in values)
    distinct = sorted(set(values), key=lambda v: (str(type(v)), v)) if values else []
    if numeric and len(distinct) > bins:
        x = np.asarray(values, dtype=float)
        edges = np.linspace(x.min(), x.max(), bins + 1)
        which = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, bins - 1)
        for b in range(bins):
            sel = which == b
            n, k = int(sel.sum()), int(np.asarray(ok)[sel].sum())
            lo, hi = wilson_interval(k, n, confidence)
            rows.append(
                {
                    "lo": float(edges[b]),
                    "hi": float(edges[b + 1]),
                    "cases": n,
                    "captured": k,
                    "rate": k / n if n else None,
                    "ci": [lo, hi],
                }
            )
        return rows
    for v in distinct:
        sel = [i for i, w in enumerate(values) if w == v and type(w) is type(v)]
        n, k = len(sel), sum(ok[i] for i in sel)
        lo, hi = wilson_interval(k, n, confidence)
        rows.append(
            {"value": v, "cases": n, "captured": k, "rate": k / n if n else None, "ci": [lo, hi]}
        )
    return rows
