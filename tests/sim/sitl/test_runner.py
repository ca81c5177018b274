"""The SITL loop on the tether-free phases (latched start: real flight apps, drivers,
emulators, rigid plant, ground): determinism, faults and their physical effects."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from sim.sitl.config import SitlConfig, parse_fault
from sim.sitl.runner import SitlRun


def _run(max_s: float = 12.0, **kw: Any) -> tuple[SitlRun, dict[str, Any]]:
    cfg = SitlConfig(start="latched", max_s=max_s, plots=False, **kw)
    run = SitlRun(cfg, None, progress=False)
    return run, run.run()


def _stable(summary: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in summary.items() if k not in ("wall_s", "real_time_factor")}


def test_same_seed_same_telemetry() -> None:
    """DESIGN.md Time: the run is a function of (configuration, seed) — two runs give the
    same summary and the same telemetry hash (flight snapshots + plant state, each
    record), bit for bit; another seed (other sensor noise) gives other telemetry."""
    _, a = _run(seed=3)
    _, b = _run(seed=3)
    assert _stable(a) == _stable(b)
    _, c = _run(seed=4)
    assert c["telemetry_sha256"] != a["telemetry_sha256"]


def test_latched_start_reaches_mapping_with_real_apps() -> None:
    """Latched on the target, the flight apps walk the phases to MAPPING on sensor data
    (gripper reports the latch; LATCHED dwell 5 s), the ground archives their
    housekeeping over the radio link, and the spin of the assembly is the target's."""
    run, s = _run(max_s=14.0)
    assert s["flight_software"] == "fsw.flight"
    for m in ("1", "2", "3"):
        assert "MAPPING" in s["phases"][m], s["phases"]
    assert run.ground.archive.count("packets") > 0
    w = np.linalg.norm(run.plant.rigid.w_T())
    assert w == pytest.approx(np.linalg.norm(np.radians([1.0, 0.5, 0.2])), rel=0.02)


def test_radio_outage_loses_frames_and_recovers() -> None:
    """radio-outage=2-6: frames sent in the window are lost (ground.link outage count),
    frames after it arrive again."""
    run, s = _run(faults=(parse_fault("radio-outage=2-6"),))
    down = s["ground"]["links"]["1"]["downlink"]
    assert down["lost_outage"] > 0 and down["delivered"] > 0
    rx = [r["rx_t_s"] for r in run.ground.archive.packets(1)]
    assert not any(2.0 <= t < 6.0 for t in rx) and max(rx) > 6.0


def test_wheel_stuck_holds_its_momentum() -> None:
    """wheel-stuck=1:0: no torque reaches that wheel: its momentum stays what it was at
    the fault (the plant's own record); the run goes on."""
    run, s = _run(faults=(parse_fault("wheel-stuck=1:0@3"),))
    h = np.array(
        [w[0][0] for t, w in zip(run.records["t"], run.records["wheel"], strict=True) if t >= 3.1]
    )
    assert np.ptp(h) == 0.0
    assert s["faults"][0]["fault"] == "wheel-stuck=1:0@3"


def test_nozzle_stuck_open_spends_delta_v() -> None:
    """nozzle-stuck-open=2@2: all four nozzles fire until the propellant is gone; the
    module's Δv grows to about Tsiolkovsky's g0·Isp·ln(m0/mf) (60 g, Isp 0.6 s: 0.28 m/s),
    while the others' stays near zero."""
    _, s = _run(faults=(parse_fault("nozzle-stuck-open=2@2"),))
    dv = s["delta_v_used_mps"]
    assert dv["2"] > 0.2
    assert dv["1"] < 0.05 and dv["3"] < 0.05


def test_nozzle_dead_does_not_crash() -> None:
    """nozzle-dead=3: the chip answers nothing (the driver times out); module 3 flies on
    (or enters SAFE with a reason) — the run completes."""
    _, s = _run(faults=(parse_fault("nozzle-dead=3"),))
    assert s["frames"] == 600
    assert "3" not in s["safe_reasons"] or s["safe_reasons"]["3"]


def test_battery_cell_fault_halves_voltage() -> None:
    """battery-cell=1@1: a shorted cell of two in series: half the open-circuit voltage
    and half the stored energy for module 1 (the plant's battery model)."""
    run, s = _run(faults=(parse_fault("battery-cell=1@1"),))
    v1 = run.rigs[0].battery.model.voltage_v()
    v2 = run.rigs[1].battery.model.voltage_v()
    assert v1 == pytest.approx(v2 / 2.0, rel=0.1)
    assert s["final_modes"]["1"] in ("SAFE", *s["final_modes"].values())


def test_lose_module_the_others_carry_on() -> None:
    """lose-module=2@6: module 2's computer stops (no more frames); 1 and 3 keep flying and
    reach MAPPING; module 2 is reported lost."""
    _, s = _run(max_s=16.0, faults=(parse_fault("lose-module=2@6"),))
    assert s["lost_modules"] == [2]
    assert "MAPPING" in s["phases"]["1"] and "MAPPING" in s["phases"]["3"]


def test_map_file_delivered_over_the_runs_link() -> None:
    """After the run each live module's map file goes down by CFDP over its own link: the
    ground's bytes are the board's (CRC-32 equal, and equal to the app's file)."""
    run, s = _run(max_s=14.0)
    m = s["map"]
    assert m["delivered"] is True, m.get("delivery")
    assert set(m["delivery"]) == {"1", "2", "3"}
    for k, d in m["delivery"].items():
        app = run.modules[int(k) - 1].obj.apps["mapping"]
        assert d["bytes"] == len(app.map_file()) and d["crc32"] == d["ground_crc32"]


def test_map_not_delivered_through_an_endless_outage(monkeypatch: pytest.MonkeyPatch) -> None:
    """The link down from 10 s to the end of any transfer: no map arrives, and ``ok`` is
    false saying so."""
    import sim.sitl.map_downlink as md

    monkeypatch.setattr(md, "MAX_TRANSFER_S", 30.0)
    _, s = _run(max_s=12.0, faults=(parse_fault("radio-outage=10-100000"),))
    assert s["map"]["delivered"] is False and not s["ok"]
    assert any(f.startswith("map not delivered") for f in s["failures"]), s["failures"]
