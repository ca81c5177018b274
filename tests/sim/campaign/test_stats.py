"""Wilson score interval and envelope binning."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import binomtest

from sim.campaign.stats import envelope, failure_causes, success_rate, wilson_interval


def test_wilson_known_value_newcombe_1998() -> None:
    """Newcombe (1998), Stat. Med. 17:857, example 81/263: Wilson 95 % CI 0.2553–0.3662;
    and 0/10: 0–0.2775 (the interval does not collapse at k = 0, unlike Wald's)."""
    lo, hi = wilson_interval(81, 263)
    assert round(lo, 4) == 0.2553 and round(hi, 4) == 0.3662
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and round(hi, 4) == 0.2775


@settings(deadline=None, max_examples=200)
@given(st.integers(1, 5000).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))),
       st.sampled_from([0.8, 0.9, 0.95, 0.99]))  # fmt: skip
def test_wilson_matches_scipy(kn: tuple[int, int], confidence: float) -> None:
    """The closed form equals scipy.stats.binomtest(k, n).proportion_ci(method='wilson')."""
    k, n = kn
    ref = binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
    lo, hi = wilson_interval(k, n, confidence)
    assert math.isclose(lo, ref.low, abs_tol=1e-12) and math.isclose(hi, ref.high, abs_tol=1e-12)
    assert 0.0 <= lo <= k / n <= hi <= 1.0


def test_wilson_rejects_bad_counts() -> None:
    with pytest.raises(ValueError, match="k <= n"):
        wilson_interval(5, 3)
    with pytest.raises(ValueError, match="confidence"):
        wilson_interval(1, 3, 1.5)


def _rec(i: int, x: float, outcome: str, cause: str | None = None) -> dict:
    return {"index": i, "params": {"x": x, "m": "rk4" if i % 2 else "euler"},
            "outcome": outcome, "cause": cause}  # fmt: skip


def test_envelope_bins_and_causes() -> None:
    """20 cases x = 0..19, captured iff x >= 10: 10 bins of width 1.9 — rate 0 below 10,
    1 above; choice values get one bin each; causes counted by label."""
    recs = [
        _rec(i, float(i), "captured" if i >= 10 else "not_captured", None if i >= 10 else "no wrap")
        for i in range(20)
    ]
    recs[3] = _rec(3, 3.0, "guard", "strain")
    bins = envelope(recs, "x", bins=10)
    assert len(bins) == 10 and sum(b["cases"] for b in bins) == 20
    assert [b["rate"] for b in bins] == [0.0] * 5 + [1.0] * 5
    by_value = envelope(recs, "m")
    assert [(b["value"], b["cases"]) for b in by_value] == [("euler", 10), ("rk4", 10)]
    assert failure_causes(recs) == {"not captured: no wrap": 9, "guard: strain": 1}
    s = success_rate(recs)
    assert s["captured"] == 10 and s["cases"] == 20
    assert s["ci"] == list(wilson_interval(10, 20))
