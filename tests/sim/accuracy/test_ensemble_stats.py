"""The §3.8 pass rule: Wilson intervals, difference of means with a floor, KS test."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as sps

from sim.accuracy.ensemble_stats import Ensemble, compare, means_agree, wilson_interval


def test_wilson_interval_matches_statsmodels_closed_form() -> None:
    """Reference: Wilson (1927) score interval, textbook values — 8 of 10 at 95 %:
    [0.4902, 0.9433]; 0 of 32: [0, 0.1072]; 32 of 32: [0.8928, 1]."""
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)
    assert wilson_interval(0, 32) == pytest.approx((0.0, 0.10718), abs=1e-4)
    assert wilson_interval(32, 32)[0] == pytest.approx(0.89282, abs=1e-4)
    with pytest.raises(ValueError, match="successes"):
        wilson_interval(11, 10)


def _ens(values: np.ndarray, captured: np.ndarray) -> Ensemble:
    return Ensemble(("a", "b"), values, captured, tuple(range(len(values))))


def test_same_distribution_passes_and_a_shifted_one_fails() -> None:
    """Two samples of one distribution pass; a mean shifted by 1.5 σ (K = 32) fails the
    difference-of-means rule and the KS test; a capture rate 32/32 vs 10/32 fails Wilson."""
    rng = np.random.default_rng(1)
    ref = _ens(rng.normal(size=(32, 2)), np.ones(32, bool))
    same = _ens(rng.normal(size=(32, 2)), np.ones(32, bool))
    assert compare(same, ref, {})["pass"]
    shifted_values = rng.normal(size=(32, 2))
    shifted_values[:, 1] += 1.5
    verdict = compare(_ens(shifted_values, np.ones(32, bool)), ref, {})
    assert not verdict["pass"] and verdict["failed"] == ["b"]
    assert not verdict["b"]["means_pass"] and not verdict["b"]["ks_pass"]
    rate = compare(_ens(rng.normal(size=(32, 2)), np.arange(32) < 10), ref, {})
    assert not rate["captured"]["pass"] and "captured" in rate["failed"]


def test_roundoff_floor_widens_the_bound_and_ks_threshold_is_bonferroni() -> None:
    """A statistic the dispersion hardly moves (spread 1e-9) but round-off moves by 1e-6:
    without the floor a 1e-7 offset fails, with it the means rule passes. The KS
    threshold is 0.05 / (number of statistics)."""
    rng = np.random.default_rng(2)
    r = 1.0 + 1e-9 * rng.normal(size=32)
    c = 1.0 + 1e-7 + 1e-9 * rng.normal(size=32)
    assert not means_agree(c, r, 0.0, 5)["means_pass"]
    ok = means_agree(c, r, 1e-6, 5)
    assert ok["means_pass"] and ok["ks_p_min"] == pytest.approx(0.01)
    assert ok["ks_p"] == pytest.approx(sps.ks_2samp(c, r).pvalue)


def test_nan_means_did_not_happen_and_is_judged_as_a_rate() -> None:
    """A latch time that is NaN in 20 of 32 candidate members but in none of the
    reference's fails on the 'happened' rate, whatever its finite values."""
    rng = np.random.default_rng(3)
    ref = _ens(rng.normal(size=(32, 2)), np.ones(32, bool))
    vals = rng.normal(size=(32, 2))
    vals[:20, 0] = np.nan
    verdict = compare(_ens(vals, np.ones(32, bool)), ref, {})
    assert not verdict["a"]["happened"]["pass"] and not verdict["a"]["pass"]
