"""Ensembles on the real plant (reduced: K = 6, 0.25–0.30 s): two independently seeded
ensembles of one model pass the §3.8 rule; a model with doubled node stiffness fails."""

from __future__ import annotations

import numpy as np
import pytest

from sim.accuracy.ensemble_stats import compare
from sim.accuracy.members import EnsemblePlan, disperse, roundoff_floors, run_ensemble

SE = {"integrator": {"method": "symplectic_euler", "dt_s": 5e-6}}
PLAN = EnsemblePlan("capture-spin", SE, horizon_s=0.30, start_s=0.25, sample_s=1e-3)


def test_dispersion_is_seeded_and_within_the_spec_bounds() -> None:
    """SPEC §3.8: start velocity ±1 mm/s per axis, target rate ±0.05 °/s, module
    attitude ±0.1°; the same seed gives the same member."""
    a, rot_a = disperse(PLAN, 7)
    b, rot_b = disperse(PLAN, 7)
    assert a == b and np.array_equal(rot_a, rot_b)
    dv = np.array(a["initial"]["velocity_I_m_s"]) - np.array([0.0, 15.0, 0.0])
    dw = np.array(a["target"]["omega_T_deg_s"]) - np.array([1.0, 0.5, 0.2])
    assert np.all(np.abs(dv) <= 1e-3) and np.all(np.abs(dw) <= 0.05)
    assert np.all(np.abs(np.degrees(rot_a)) <= 0.1) and rot_a.shape == (3, 3)
    assert disperse(PLAN, 8)[0] != a


@pytest.mark.slow
def test_same_model_passes_and_doubled_stiffness_fails() -> None:
    """Reference: the same model, an independent ensemble (seeds 100–105 against 0–5).
    Same model: the capture rate (Wilson) and every statistic's KS test (p ≥ 0.05 / 18)
    pass, and so does the difference-of-means rule for the peak penetration. With the
    tether nodes' Hertz stiffness doubled (2e6 N/m^1.5) the rule fails. (The peak
    penetration is the deepest point of all, a module corner at K = 1e7: it does not
    see the node stiffness.) (The means rule is not corrected for the 17
    statistics: an identical model fails one of them with probability ≈ 1 − 0.954^17 ≈
    55 % — seen here on module 2's distance — so "all pass" is not asserted.)"""
    ref = run_ensemble(PLAN, list(range(6)))
    same = run_ensemble(PLAN, list(range(100, 106)))
    floors = roundoff_floors(PLAN, [0, 1])
    ok = compare(same, ref, floors)
    assert same.seeds == tuple(range(100, 106))
    assert ok["captured"]["pass"]
    assert all(
        v.get("ks_pass", True) for k, v in ok.items() if isinstance(v, dict) and k != "captured"
    )
    assert ok["peak_penetration_m"]["pass"]
    stiff = EnsemblePlan(
        "capture-spin", {**SE, "contact": {"node_stiffness": 2e6}}, 0.30, 0.25, 1e-3
    )
    wrong = compare(run_ensemble(stiff, list(range(100, 106))), ref, floors)
    print("same-model failures:", ok["failed"], "doubled-K failures:", wrong["failed"])
    assert not wrong["pass"], wrong
