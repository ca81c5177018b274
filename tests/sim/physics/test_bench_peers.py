"""``bolas sim bench`` end to end (short), and its outcome comparison. (The MuJoCo peer's
agreement and calibration tests are in ``tests/sim/peers``.)"""

from __future__ import annotations

from pathlib import Path

import pytest


def test_work_precision_quick(tmp_path: Path) -> None:
    """Reference: the benchmark's contract — every integrator at every step gets a row
    with wall time and error, or a refusal naming the computed limit (RK4 on the contact
    scene: explicit friction), and the work–precision PNG is written."""
    from sim.physics.bench import PLAN, work_precision
    from sim.viz.plots import work_precision as plot

    res = work_precision(quick=True)
    res["plot"] = str(plot(res["rows"], tmp_path, "work–precision"))
    n_rows = sum(len(d) for plan in PLAN.values() for d in plan["steps"].values())
    assert len(res["rows"]) == n_rows
    for row in res["rows"]:
        assert ("refused" in row and "stability limit" in row["refused"]) or row["wall_s"] > 0
    snap = [r for r in res["rows"] if r["scene"] == "tether-snap" and "error_m" in r]
    assert all(r["error_m"] < 1e-3 for r in snap if r["integrator"] != "implicit_euler")
    assert Path(res["plot"]).stat().st_size > 0
    assert res["reference"]["tether-snap"]["noise_floor_m"] < 1e-4
    # chaos floor: over these short horizons a 1e-14 m start perturbation of the nodes
    # moves the modules by round-off amounts only (the snap's arms are still slack: not at
    # all); on the taut capture 0 would mean the perturbation was not applied
    assert 0.0 <= res["reference"]["tether-snap"]["chaos_floor_m"] < 1e-9
    assert 0.0 < res["reference"]["capture-spin"]["chaos_floor_m"] < 1e-9
    assert not res["goal"]["ill_posed"]
    for row in res["rows"]:
        if "error_m" in row:
            checks = PLAN[row["scene"]]["quick_checkpoints_s"]
            assert sorted(row["error_at_m"]) == [f"{t:g}" for t in checks]
            assert row["error_at_m"][f"{checks[0]:g}"] <= row["error_m"] + 1e-3
            assert len(row["latch_times_s"]) == 3 and isinstance(row["same_outcome"], bool)
    assert res["ok"] is res["goal"]["met"] is False  # quick: the goal is never met


def test_same_outcome_compares_latch_times() -> None:
    """Every capture-spin run latches all three modules, so counting latched modules can
    never fail; latch times can: a module latching 3 ms later than the reference (whose
    own step sensitivity is 0.4 ms) is a different outcome, one that never latched too."""
    from sim.physics.bench import latch_tolerance_s, same_outcome

    ref = {"latch_times_s": [0.30, 0.41, 0.52]}
    ref2 = {"latch_times_s": [0.3004, 0.41, 0.5201]}
    tol = latch_tolerance_s(ref, ref2)
    assert tol == pytest.approx(1e-3)  # max(2 samples of 0.5 ms, 2 x 0.4 ms)
    assert same_outcome({"latch_times_s": [0.3006, 0.4101, 0.52]}, ref, tol)["same"]
    late = same_outcome({"latch_times_s": [0.30, 0.413, 0.52]}, ref, tol)
    assert not late["same"] and late["latch_time_max_diff_s"] == pytest.approx(3e-3)
    assert not same_outcome({"latch_times_s": [0.30, None, 0.52]}, ref, tol)["same"]
