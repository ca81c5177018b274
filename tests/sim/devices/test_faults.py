"""Fault injection: each fault gives the driver behaviour documented in sim/devices/faults.py
(and drivers/link.py). In-memory rig, lock-step (the clock stands still in an exchange)."""

from __future__ import annotations

import os
import time
import tty

import numpy as np
import pytest
from pydantic import ValidationError

from drivers.devices import VisionDriver
from drivers.link import LinkPolicy
from drivers.transports import FdByteStream, SerialByteStream
from hal.health import Fault, LinkState
from sim.devices.endpoints import BackgroundServer, CobsEndpoint
from sim.devices.faults import FaultConfig
from sim.devices.plant import StandalonePlant
from sim.devices.rig import InMemoryRig
from sim.devices.vision import VisionEmulator

POLICY = LinkPolicy(retries=2, not_responding_after=3)


def _rig(**faults: FaultConfig) -> tuple[StandalonePlant, InMemoryRig]:
    plant = StandalonePlant()
    return plant, InMemoryRig(plant, faults)


def test_fault_config_is_validated() -> None:
    """Out-of-range probabilities and unknown device names are refused, naming them."""
    with pytest.raises(ValidationError, match="drop_probability"):
        FaultConfig(drop_probability=1.5)
    with pytest.raises(ValidationError, match="delay_s"):
        FaultConfig(delay_s=-1.0)
    with pytest.raises(ValueError, match="'wheel7'"):
        InMemoryRig(StandalonePlant(), {"wheel7": FaultConfig()})


@pytest.mark.parametrize("device", ["imu", "vision", "radio", "wheel1"])
def test_dead_device_times_out_then_not_responding_then_recovers(device: str) -> None:
    """Dead: each exchange makes 1 + retries attempts and fails with TIMEOUT; after 3
    failed exchanges the link is NOT_RESPONDING and exchanges make a single attempt; when
    the device answers again the link is OK."""
    _, rig = _rig(**{device: FaultConfig(dead=True)})
    d = rig.drivers(policy=POLICY)
    call = {
        "imu": d.imu.read,
        "vision": d.vision.read_pose,
        "radio": d.radio.read_status,
        "wheel1": d.wheels[1].read_telemetry,
    }[device]
    driver = {"imu": d.imu, "vision": d.vision, "radio": d.radio, "wheel1": d.wheels[1]}[device]
    for i in range(3):
        r = call()
        assert not r.valid and r.fault is Fault.TIMEOUT
        assert driver.health.requests == 3 * (i + 1)
    assert driver.health.state is LinkState.NOT_RESPONDING
    call()
    assert driver.health.requests == 10  # one attempt only while not responding
    endpoint = rig.endpoints[device]
    endpoint.faults.config.dead = False
    assert call().valid
    assert driver.health.state is LinkState.OK and driver.health.consecutive_failures == 0


def test_all_replies_dropped_is_a_timeout_and_some_dropped_is_retried() -> None:
    """drop 1.0 → TIMEOUT after 3 attempts; drop 0.5 → retries, and every reading that
    comes back valid equals the plant (nothing made up)."""
    _, rig = _rig(imu=FaultConfig(drop_probability=1.0))
    imu = rig.drivers(policy=POLICY).imu
    r = imu.read()
    assert r.fault is Fault.TIMEOUT and imu.health.timeouts == 3
    _, rig = _rig(battery=FaultConfig(drop_probability=0.5, seed=3))
    bat = rig.drivers(policy=POLICY).battery
    readings = [bat.read_telemetry() for _ in range(40)]
    assert bat.health.retries > 0
    valid = [x for x in readings if x.valid]
    assert 10 < len(valid) < 40
    assert all(x.state_of_charge == pytest.approx(0.8, abs=0.005) for x in valid)
    assert all(x.fault is Fault.TIMEOUT for x in readings if not x.valid)


@pytest.mark.parametrize("device", ["imu", "vision", "radio"])
def test_corrupt_replies_are_dropped_and_counted(device: str) -> None:
    """corrupt 1.0 → every reply fails its CRC: counted in corrupt_frames, the exchange
    fails with CORRUPT (not TIMEOUT), nothing invalid is passed on as valid."""
    _, rig = _rig(**{device: FaultConfig(corrupt_probability=1.0, seed=1)})
    d = rig.drivers(policy=POLICY)
    driver, call = {
        "imu": (d.imu, d.imu.read),
        "vision": (d.vision, d.vision.read_pose),
        "radio": (d.radio, d.radio.read_status),
    }[device]
    r = call()
    assert not r.valid and r.fault is Fault.CORRUPT
    assert driver.health.corrupt_frames >= 3 and driver.health.replies == 0


def test_corrupt_chunks_are_requested_again() -> None:
    """Vision transfer with 20 % of frames corrupted: lost chunks are asked for again with
    GET_CHUNKS, and the frame that comes back is the exact ray cast (CRC-32 checked)."""
    _, rig = _rig(vision=FaultConfig(corrupt_probability=0.2, seed=5))
    v = rig.drivers(policy=LinkPolicy(retries=6)).vision
    frame = v.read_depth_frame()
    assert frame.valid
    assert v.chunks_requested_again > 0 and v.health.corrupt_frames > 0
    assert np.nanmin(frame.depth_m) == pytest.approx(2.425, abs=0.01)


@pytest.mark.parametrize("device", ["vision", "radio"])
def test_garbage_before_replies_is_skipped(device: str) -> None:
    """Random bytes before every reply: dropped and counted in garbage_bytes; the reply
    still decodes on the first attempt."""
    _, rig = _rig(**{device: FaultConfig(garbage_probability=1.0, seed=2)})
    d = rig.drivers(policy=POLICY)
    driver, call = (d.vision, d.vision.read_pose) if device == "vision" else (
        d.radio, d.radio.read_status)  # fmt: skip
    results = [call() for _ in range(10)]
    assert all(r.valid for r in results)
    assert driver.health.garbage_bytes > 0 and driver.health.retries == 0


def test_delay_in_lockstep_is_timeout_and_late_reply_is_stale() -> None:
    """delay 0.1 s with the clock standing still: TIMEOUT; after the clock moves the late
    replies arrive and are counted stale, never taken for a later request's answer."""
    plant, rig = _rig(wheel0=FaultConfig(delay_s=0.1))
    w = rig.drivers(policy=POLICY).wheels[0]
    assert w.read_telemetry().fault is Fault.TIMEOUT
    plant.advance(0.2)
    second = w.read_telemetry()
    assert second.fault is Fault.TIMEOUT
    assert w.health.stale_replies == 3


def test_delay_within_the_wait_on_a_real_port_is_harmless() -> None:
    """On a pty with wall-clock time, a 30 ms delay within a 500 ms wait costs nothing; a
    delay beyond the wait gives TIMEOUT and stale replies later."""
    master, slave = os.openpty()
    tty.setraw(slave)
    port = SerialByteStream.open(os.ttyname(slave))
    plant = StandalonePlant()
    faults = FaultConfig(delay_s=0.03)
    endpoint = CobsEndpoint(FdByteStream(master), VisionEmulator(plant), faults, time.monotonic)
    try:
        with BackgroundServer(endpoint):
            v = VisionDriver(port, time.monotonic, LinkPolicy(timeout_s=0.5, retries=0))
            assert v.read_pose().valid
            faults.delay_s = 0.15
            v.link.tracker.policy = LinkPolicy(timeout_s=0.05, retries=0)
            assert v.read_pose().fault is Fault.TIMEOUT
            time.sleep(0.2)
            v.link.tracker.policy = LinkPolicy(timeout_s=0.5, retries=0)
            assert v.read_pose().valid
            assert v.health.stale_replies == 1
    finally:
        port.close()
        os.close(slave)
        os.close(master)


def test_stuck_out_of_range_is_flagged_and_stuck_in_range_passes() -> None:
    """A field stuck outside its valid range is flagged (NaN, valid False, OUT_OF_RANGE);
    stuck at its first value (in range) it is passed on unchanged while the plant moves."""
    plant, rig = _rig(wheel0=FaultConfig(stuck={"Speed": 5000.0}),
                      wheel1=FaultConfig(stuck={"Speed": None}))  # fmt: skip
    d = rig.drivers()
    t = d.wheels[0].read_telemetry()
    assert not t.valid and t.fault is Fault.OUT_OF_RANGE and t.flags == ("Speed",)
    assert np.isnan(t.speed_radps) and d.wheels[0].health.out_of_range == 1
    first = d.wheels[1].read_telemetry()
    plant.wheel_speed[1] = 100.0
    later = d.wheels[1].read_telemetry()
    assert later.valid and later.speed_radps == first.speed_radps == 0.0


def test_vision_pose_stuck_far_away_is_flagged() -> None:
    """A pose beyond the board's plausible range is flagged, never valid."""
    _, rig = _rig(vision=FaultConfig(stuck={"r_C_m": [1000.0, 0.0, 0.0]}))
    pose = rig.drivers().vision.read_pose()
    assert not pose.valid and pose.flags == ("r_C_m",) and np.all(np.isnan(pose.r_C_m))


def test_noise_beyond_the_range_is_flagged_never_passed() -> None:
    """Voltage noise of 3 V std around ~7.9 V: readings outside [5, 9] V are flagged
    invalid; every valid reading lies inside the range."""
    _, rig = _rig(battery=FaultConfig(noise={"Voltage": 3.0}, seed=4))
    bat = rig.drivers().battery
    readings = [bat.read_telemetry() for _ in range(60)]
    flagged = [r for r in readings if r.fault is Fault.OUT_OF_RANGE]
    valid = [r for r in readings if r.valid]
    assert flagged and valid
    assert all(5.0 <= r.voltage_v <= 9.0 for r in valid)
    assert all(np.isnan(r.voltage_v) and r.flags == ("Voltage",) for r in flagged)
    assert bat.health.out_of_range == len(flagged)


def test_radio_rssi_stuck_out_of_range_is_flagged() -> None:
    """RSSI stuck at +100 dBm (impossible) is flagged in the status."""
    _, rig = _rig(radio=FaultConfig(stuck={"rssi_dbm": 100.0}))
    rig.radio.deliver(b"x")
    radio = rig.drivers().radio
    status = radio.read_status()
    assert not status.valid and status.flags == ("rssi_dbm",) and np.isnan(status.rssi_dbm)
