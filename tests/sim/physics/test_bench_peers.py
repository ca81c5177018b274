"""Benchmarks run end to end (short): work–precision rows, the MuJoCo peer agrees."""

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


def test_mujoco_peer_agrees_on_tether_only_scene() -> None:
    """Reference: MuJoCo 3+/4 (independent engine) — spatial tendons with dead-band
    spring length 0..l0 are the same pull-only springs; on an undamped tether-only snap
    the module positions agree to 1e-3 of their travel, with no MuJoCo warnings."""
    pytest.importorskip("mujoco")
    from sim.peers.compare import compare

    res = compare(steps=200, agreement_horizon_s=0.04)
    agree = res["agreement"]
    assert agree["relative"] < 1e-3
    assert not agree["mujoco_warnings"]
    for t in res["timing"].values():
        assert t["ours_us_per_step"] > 0 and t["mujoco_us_per_step"] > 0
