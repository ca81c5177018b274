"""The flight software and the bench server as two OS processes (HIL, issue 8).

Bench: ``bolas hil serve`` (``sim/bench/configs/bench*.toml``): the emulators and the
``BenchPlant`` in wall-clock real time; vision and radio on pty pairs paced at their baud
rates, the eight CAN devices on python-can ``udp_multicast`` (paced at 1 Mbit/s, FD data
phase 5 Mbit/s) inside a loopback-only network namespace. Flight: ``bolas fsw run``
(``bolas fsw run --telemetry-out``) on the rendered flight TOML: it starts in
SEPARATION, points with its wheels (damping the separation tumble) and keeps the tether
taut with open-loop pulses, and moves to APPROACH once ``capture.SEPARATION_MAX_S`` is
over (no tension sensor) and the (one-module) swarm agrees.

References: the plant's truth time series (both processes stamp on CLOCK_MONOTONIC), the
DBC resolutions of the telemetry signals (``drivers/can/bolas.dbc``: wheel Speed 0.002
rad/s, Soc 0.5 %, Voltage 1 mV), the emulator's own pulse count, and
``sim.devices.faults`` for what each injected fault must do to the driver counters.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.hil.harness import NetnsUnavailableError, fly

FLIGHT_S = 10.0
#: frames the flight must have run (half of 50 Hz x FLIGHT_S): a loaded machine runs longer
MIN_FRAMES = int(0.5 * 50 * FLIGHT_S)
ERRORS = ("timeouts", "retries", "corrupt_frames", "garbage_bytes", "stale_replies",
          "out_of_range", "device_errors")  # fmt: skip
CAN = ("wheel0", "wheel1", "wheel2", "battery", "valve", "nozzle", "imu", "magnetorquer")


def _fly(tmp: Path, bench: str, flight: str) -> tuple[dict[str, Any], dict[str, Any]]:
    try:
        # run until the frames are done, however busy the machine: never wall-time bound
        return fly(tmp, bench, flight, FLIGHT_S, min_frames=MIN_FRAMES)
    except NetnsUnavailableError as error:
        pytest.skip(f"cross-process CAN needs a network namespace: {error}")


def _series(truth: dict[str, Any], key: str) -> tuple[np.ndarray, np.ndarray]:
    s = truth["samples"]
    return np.array([x["t_mono_s"] for x in s]), np.array([x[key] for x in s], dtype=float)


def _check_against_truth(truth: dict[str, Any], f: dict[str, Any]) -> None:
    """Wheel speeds, battery, thruster firings, mode sequence, bus statistics."""
    summary, tlm = f["summary"], f["telemetry"]
    assert summary["ok"] and summary["faults"] == 0
    assert summary["frames"] >= MIN_FRAMES
    changes = [e["text"] for e in f["events"] if e["name"] == "CHANGED"]
    assert any("SEPARATION -> APPROACH" in c for c in changes), changes
    assert summary["mode"] == "APPROACH"
    # wheel speeds: flight's last reading vs plant truth at the reading's time; allowance:
    # DBC LSB + what the wheel can change within one plant step and the reply latency
    # (the wheel's own rate of change measured in the truth within ±0.1 s of the reading)
    t, w = _series(truth, "wheel_speed_radps")
    rates = np.abs(np.diff(w, axis=0)) / np.diff(t)[:, None]
    for i in range(3):
        d = f["devices"][f"wheel{i}"]
        expected = np.interp(d["last_t_s"], t, w[:, i])
        near = np.abs(t[1:] - d["last_t_s"]) <= 0.1
        tol = 0.002 + float(np.max(rates[near, i], initial=0.0)) * 0.03
        assert abs(d["last_speed_radps"] - expected) <= tol, (i, d, expected, tol)
    assert np.max(np.abs(w[-1])) > 0.1  # the wheels did work (pointing)
    # pointing damps the separation tumble (closed loop through IMU, wheels and plant)
    _, rate = _series(truth, "w_B_radps")
    assert np.linalg.norm(rate[-1]) < 0.25 * np.linalg.norm(rate[0])
    # battery: power app's SoC and voltage vs the battery model at its last reading
    tb = f["devices"]["battery"]["health"]["last_reply_t_s"]
    t, soc = _series(truth, "battery_soc")
    assert abs(tlm["power.SOC"] - np.interp(tb, t, soc)) <= 0.005 + 1e-9
    t, v = _series(truth, "battery_voltage_v")
    assert abs(tlm["power.VOLTAGE"] - np.interp(tb, t, v)) <= 0.001 + 1e-6
    # thruster: every pulse the flight counts was fired by the chip, once (retries are
    # retransmissions the chip answers from its cache); the chip may have fired a pulse the
    # flight never heard back about — at most one per nozzle exchange that failed outright
    fired = truth["emulators"]["nozzle"]["pulses_fired"]
    nz = f["devices"]["nozzle"]["health"]
    failed_exchanges = nz["requests"] - nz["retries"] - nz["replies"]
    assert tlm["propulsion.FIRINGS"] >= FLIGHT_S / 2.0 - 1
    assert tlm["propulsion.FIRINGS"] <= fired <= tlm["propulsion.FIRINGS"] + failed_exchanges
    # CAN: what the bench counted equals what its endpoints answered; paced below 1 Mbit/s
    can = truth["can"]["can0"]
    ep = truth["endpoints"]
    assert can["frames_to_devices"] >= sum(ep[d]["requests"] for d in CAN)
    assert 0.0 < can["bus_load"] <= can["bus_load_peak"] < 1.0
    assert can["frames_per_s"] < 8000.0


@pytest.mark.hil
@pytest.mark.timeout(90)
def test_clean_links_fly_separation_and_approach(tmp_path: Path) -> None:
    """Clean links: flight telemetry = plant truth and every bus error counter is zero."""
    truth, f = _fly(tmp_path, "bench.toml", "flight.toml")
    _check_against_truth(truth, f)
    assert f["telemetry"]["propulsion.FIRINGS"] == truth["emulators"]["nozzle"]["pulses_fired"]
    for name, dev in f["devices"].items():
        bad = {k: dev["health"][k] for k in ERRORS if dev["health"][k]}
        assert not bad, (name, bad)
        assert dev["health"]["state"] == "ok"
    for name, e in truth["endpoints"].items():
        assert e["bad_requests"] == 0 and e["dropped"] == 0 and e["corrupted"] == 0, name
        if name != "radio":  # the radio answers no data frame; it only transmits them
            assert e["replies_sent"] == e["requests"], name
    assert truth["serial"]["uhf"]["bytes_to_device"] > 0  # housekeeping went on the air


@pytest.mark.hil
@pytest.mark.timeout(90)
def test_injected_errors_are_counted_and_survived(tmp_path: Path) -> None:
    """Dropped, corrupted, garbage-prefixed and delayed replies (bench_faults.toml): the
    drivers count them (``sim.devices.faults``: drop → timeout + retry, corrupt → CRC drop,
    garbage → resync) and the flight software still flies the scene, matching truth."""
    truth, f = _fly(tmp_path, "bench_faults.toml", "flight_faults.toml")
    _check_against_truth(truth, f)
    h = {name: d["health"] for name, d in f["devices"].items()}
    ep = truth["endpoints"]
    assert ep["nozzle"]["dropped"] + ep["wheel0"]["dropped"] > 0
    assert ep["imu"]["corrupted"] + ep["nozzle"]["corrupted"] + ep["vision"]["corrupted"] > 0
    assert h["imu"]["corrupt_frames"] + h["nozzle"]["corrupt_frames"] > 0
    assert h["wheel0"]["retries"] + h["nozzle"]["retries"] > 0
    assert h["wheel0"]["timeouts"] + h["nozzle"]["timeouts"] > 0
    assert h["vision"]["garbage_bytes"] + h["vision"]["corrupt_frames"] > 0
    assert h["battery"]["replies"] > 0  # delayed within the driver's wait: answered
    assert f["summary"]["mode"] != "SAFE"
