"""The composition root over the real drivers and the sim.devices emulators (in-memory)."""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from drivers.ccsds import pus
from drivers.ccsds.packets import build_tc, module_apid, parse_tm
from fsw.core.modes import Mode
from fsw.flight import (
    FlightConfig,
    build_module,
    components,
    critical_opcodes,
    memory_transports,
)
from fsw.flight.cli import register_run
from sim.devices.plant import StandalonePlant
from sim.devices.rig import InMemoryRig

KEY = bytes(range(32))
EXAMPLE = Path(__file__).resolve().parents[3] / "deploy" / "flight.example.toml"
CAN_DEVICES = ("wheel0", "wheel1", "wheel2", "battery", "valve", "nozzle", "imu",
               "magnetorquer")  # fmt: skip


def transports(rig: InMemoryRig) -> dict[str, Any]:
    """One in-memory endpoint per driver (its own CAN node, as one socket per driver)."""
    t = memory_transports(rig)
    assert set(t) == {"vision", "radio", *CAN_DEVICES}
    return t


def fly(frames: int, module_id: int = 1, uplink: list[tuple[int, bytes]] | None = None):
    """Build a module on a fresh rig and run ``frames`` lock-step frames of 20 ms."""
    plant = StandalonePlant()
    rig = InMemoryRig(plant)
    m = build_module(FlightConfig.for_module(module_id), transports(rig), key=KEY)
    snapshots = []
    pending = dict(uplink or [])
    for k in range(frames):
        if k in pending:
            rig.radio.deliver(pending[k], -80.0)
        m.step()
        rig.prepare(0.02)
        plant.advance(0.02)
        rig.advance()
        snapshots.append(repr(sorted(m.telemetry().items())))
    return m, rig, snapshots


def test_100_frames_are_deterministic() -> None:
    """Two runs from the same start give identical telemetry every frame and identical
    bytes on the air (SimulatedClock, no wall-clock or random input anywhere)."""
    m1, rig1, s1 = fly(100)
    _m2, rig2, s2 = fly(100)
    assert s1 == s2
    assert rig1.radio.air_out == rig2.radio.air_out
    assert m1.mode is Mode.DEPLOYED  # STOWED_DWELL_S = 1 s after boot
    assert m1.core.scheduler.faults == 0


def test_uplinked_telecommand_runs_and_is_reported() -> None:
    """A TC[8,1] built and signed as the ground does (drivers.ccsds.build_tc), delivered
    over the air to the radio emulator, goes through the real radio driver, KISS/SMACK,
    the acceptor (TM[1,1]) and core.command; a forged copy is rejected with an event."""
    opcode = next(o for o, n, _ in _table() if n == "cmd.NOOP")
    payload = pus.encode_function(opcode, [])
    good = build_tc(module_apid(1), 0, 8, 1, payload, key=KEY, spi=1, sequence_number=1)
    forged = build_tc(module_apid(1), 1, 8, 1, payload, key=bytes(32), spi=1, sequence_number=2)
    m, rig, _ = fly(30, uplink=[(10, good), (20, forged)])
    assert m.core.dispatcher.noops == 1
    assert m.telemetry()["comms.TC_REJECTED_COUNT"] == 1
    assert "comms.TC_REJECTED" in m.core.events.names()
    kinds = [(p.service, p.subtype) for p in (parse_tm(raw) for _, raw in rig.radio.air_out)]
    assert (1, 1) in kinds and (1, 2) in kinds and (1, 7) in kinds and (3, 25) in kinds


def test_inflate_is_critical_at_the_link() -> None:
    """disposal.INFLATE needs a TC[8,200] arm at the acceptor (on top of disposal.ARM)."""
    names = {n for o, n, _ in _table() if o in critical_opcodes()}
    assert "disposal.INFLATE" in names and "comms.REKEY" in names


def _table():
    plant = StandalonePlant()
    rig = InMemoryRig(plant)
    m = build_module(FlightConfig.for_module(1), transports(rig), key=KEY)
    return m.core.dispatcher.table()


def test_example_configuration_validates_as_a_whole() -> None:
    """deploy/flight.example.toml is a FlightConfig (every section, every device)."""
    cfg = FlightConfig.from_toml(EXAMPLE)
    assert cfg.core.module_id == 1 and cfg.devices.wheels.nodes == (0, 1, 2)
    assert cfg.serial["uhf"].baudrate == 115200 and cfg.can["can0"].fd


def test_bad_configuration_names_the_field() -> None:
    """A device on an undeclared bus, or an app in an unknown rate group, is refused with
    the field and the value in the message."""
    data = tomllib.loads(EXAMPLE.read_text())
    data["devices"]["imu"]["bus"] = "can7"
    with pytest.raises(ValidationError, match=r"devices.imu.bus = 'can7'"):
        FlightConfig.model_validate(data)
    with pytest.raises(ValidationError, match=r"apps.groups.adcs = 'turbo'"):
        FlightConfig.model_validate({"apps": {"groups": {"adcs": "turbo"}}})


@settings(max_examples=50, deadline=None)
@given(st.lists(st.integers(-5, 20), min_size=3, max_size=3))
def test_wheel_nodes_validator(nodes: list[int]) -> None:
    """Wheel nodes are accepted iff three distinct values in 0..15."""
    ok = len(set(nodes)) == 3 and all(0 <= n <= 15 for n in nodes)
    try:
        FlightConfig.model_validate({"devices": {"wheels": {"bus": "memory", "nodes": nodes}}})
    except ValidationError as error:
        assert not ok and "nodes" in str(error)
    else:
        assert ok


def test_missing_or_unknown_transports_are_refused() -> None:
    """A 'memory' device without an endpoint, or an unknown endpoint name: ValueError."""
    rig = InMemoryRig(StandalonePlant())
    t = transports(rig)
    del t["imu"]
    with pytest.raises(ValueError, match="imu"):
        build_module(FlightConfig.for_module(1), t, key=KEY)
    with pytest.raises(ValueError, match="unknown device"):
        build_module(FlightConfig.for_module(1), {**transports(rig), "laser": None}, key=KEY)


def test_components_hold_core_and_apps_once() -> None:
    """The dictionary set: core services then the eight apps, names unique."""
    names = [c.NAME for c in components()]
    assert len(names) == len(set(names))
    assert {"adcs", "propulsion", "power", "comms", "mapping", "capture", "disposal",
            "swarm", "modes", "cmd"} <= set(names)  # fmt: skip


def test_run_check_validates_without_opening_ports() -> None:
    """``bolas fsw run --config X --check`` (register_run) validates the example only."""
    parser = argparse.ArgumentParser()
    register_run(parser.add_subparsers())
    args = parser.parse_args(["run", "--config", str(EXAMPLE), "--check"])
    assert args.handler(args) == {"config": str(EXAMPLE), "module": 1, "ok": True,
                                  "checked": True}  # fmt: skip
    bad = parser.parse_args(["run", "--config", "/nonexistent.toml", "--check"])
    with pytest.raises(ValueError, match="no such file"):
        bad.handler(bad)


def test_run_on_real_transports_with_nothing_attached(tmp_path: Path) -> None:
    """``bolas fsw run`` opens pyserial ``loop://`` ports and python-can ``virtual`` buses
    (the real transport classes), runs 0.3 s on the monotonic clock with no device
    answering — every driver times out, no task faults, the module stays up — and closes."""
    from drivers.ccsds.keys import write_key_file

    key = write_key_file(tmp_path / "module_2.key", KEY)
    cfg = f"""
[core]
module_id = 2
[keys]
key_file = "{key}"
[serial.vision]
url = "loop://"
[serial.uhf]
url = "loop://"
[can.can0]
interface = "virtual"
channel = "bolas-test-run"
[link]
timeout_s = 0.0
retries = 0
[devices.vision]
port = "vision"
[devices.radio]
port = "uhf"
[devices.wheels]
bus = "can0"
[devices.battery]
bus = "can0"
[devices.valve]
bus = "can0"
[devices.nozzle]
bus = "can0"
[devices.imu]
bus = "can0"
[devices.magnetorquer]
bus = "can0"
"""
    path = tmp_path / "flight.toml"
    path.write_text(cfg)
    parser = argparse.ArgumentParser()
    register_run(parser.add_subparsers())
    args = parser.parse_args(["run", "--config", str(path), "--seconds", "0.3"])
    result = args.handler(args)
    assert result["ok"] and result["module"] == 2 and result["faults"] == 0
    assert 5 <= result["frames"] <= 16  # 50 Hz for 0.3 s (loaded machine: slips allowed)


def test_one_module_flies_the_whole_mission_on_the_emulators() -> None:
    """Real drivers + sim.devices emulators: STOWED → … → DISPOSAL driven only by what the
    devices report (target range from the vision emulator as the plant's target is
    brought closer; no gripper or tether emulator yet, so separation ends on time and the
    wrap is taken as latch — LATCH_WITHOUT_GRIPPER); the map covers only the face the
    camera sees; the valve emulator's pressure (benzoic acid, ≤ 0.1 Pa) verifies the
    inflation and the radio emulator's beacon is on."""
    import numpy as np

    plant = StandalonePlant()
    rig = InMemoryRig(plant)
    m = build_module(FlightConfig.for_module(1), transports(rig), key=KEY)
    for name, value in {
        "capture.SEPARATION_MAX_S": 2.0, "capture.LATCHED_DWELL_S": 1.0,
        "capture.MAPPING_MAX_S": 12.0, "capture.LATCH_WITHOUT_GRIPPER": True,
        "mapping.DEPTH_PERIOD_S": 2.0,
    }.items():  # fmt: skip
        m.core.parameters.set(name, value)
    entered: dict[str, float] = {}
    for _ in range(round(120.0 / 0.02)):
        mode = m.mode
        entered.setdefault(mode.value, plant.t)
        if mode is Mode.APPROACH:
            plant.target_r_C_m = np.array([0.0, 0.0, 2.0])
        elif mode is Mode.CAPTURE:
            plant.target_r_C_m = np.array([0.0, 0.0, 0.9])
        m.step()
        rig.prepare(0.02)
        plant.advance(0.02)
        rig.advance()
    order = ["STOWED", "DEPLOYED", "SEPARATION", "APPROACH", "CAPTURE", "LATCHED", "MAPPING",
             "DISPOSAL"]  # fmt: skip
    assert list(entered) == order
    assert [entered[k] for k in order] == sorted(entered[k] for k in order)
    pts = m.apps["mapping"].map.points()  # type: ignore[attr-defined]
    assert len(pts) and np.all(np.abs(np.abs(pts).max(axis=1) - 1.15 / 2) < 0.05)
    disposal = m.apps["disposal"]
    assert disposal.verified  # type: ignore[attr-defined]
    assert rig.radio.beacon_enabled and rig.valve.model.pressure_pa >= 0.05
    assert m.core.scheduler.faults == 0


def test_the_ground_decodes_everything_the_module_sends() -> None:
    """The ground segment (ground.station with the exported dictionary) decodes every
    downlinked packet of a 3 s run — housekeeping samples match their declared types
    (records as JSON), events format with their fields — and its TC runs on board."""
    from drivers.ccsds.framing import encode_frame
    from fsw.core.dictionary import Dictionary as FswDictionary
    from ground.dictionary import Dictionary
    from ground.station import GroundStation

    export = FswDictionary(components()).export()
    station = GroundStation(Dictionary.from_data(export), {1: KEY})
    up = station.command(1, "modes.SET_MODE", {"mode": "SAFE"})
    m, rig, _ = fly(150, uplink=[(60, up.packet)])
    assert m.mode is Mode.SAFE
    rows = []
    for t, raw in rig.radio.air_out:
        for rec in station.receive(1, t, encode_frame(raw)):
            assert not hasattr(rec, "reason"), rec
            rows.append(rec.decoded)  # type: ignore[union-attr]
    hk = [s for r in rows if r["kind"] == "housekeeping" for s in r["samples"]]
    assert hk and not [s for s in hk if "error" in s]
    names = {s["channel"] for s in hk}
    assert {"adcs.Q_IB", "power.SOC", "modes.MODE", "swarm.PHASE"} <= names
    texts = [r["text"] for r in rows if r["kind"] == "event"]
    assert any("mode STOWED -> DEPLOYED" in t for t in texts)
    stages = [r["stage"] for r in rows if r["kind"] == "verification"]
    assert "acceptance_success" in stages and "completion_success" in stages


def _fly_with_faults(faults: dict[str, Any], seconds: float) -> Any:
    from sim.devices.faults import FaultConfig

    plant = StandalonePlant()
    rig = InMemoryRig(plant, {k: FaultConfig(**v) for k, v in faults.items()})
    m = build_module(FlightConfig.for_module(1), transports(rig), key=KEY)
    for _ in range(round(seconds / 0.02)):
        m.step()
        rig.prepare(0.02)
        plant.advance(0.02)
        rig.advance()
    return m


def test_dead_imu_ends_in_safe_with_the_reason() -> None:
    """IMU emulator dead: after IMU_SAFE_COUNT (50) invalid readings at 10 Hz in DEPLOYED
    the module is in SAFE, IMU_LOST names it, nothing crashed."""
    m = _fly_with_faults({"imu": {"dead": True}}, 10.0)
    assert m.mode is Mode.SAFE
    texts = [r.text for r in m.core.events.records() if r.name in ("IMU_LOST", "ENTERED_SAFE")]
    assert any("IMU" in t for t in texts) and m.core.scheduler.faults == 0


def test_nozzle_stuck_open_ends_in_safe() -> None:
    """Nozzle chip reporting all four nozzles open between pulses (stuck-open fault):
    STUCK_OPEN and SAFE at the first check after the first firing."""
    m = _fly_with_faults({"nozzle": {"stuck": {"FiringMask": 15}}}, 12.0)
    assert m.mode is Mode.SAFE
    assert "propulsion.STUCK_OPEN" in m.core.events.names()
