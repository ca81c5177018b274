"""Measure the HIL runs for ``benchmarks/hil.md``: ``.venv/bin/python -m tests.hil.record``.

Runs the clean and the fault-injected scene of ``tests/hil/test_flight_over_bench.py``
(bench + flight as two processes, ptys + udp_multicast CAN in a loopback namespace) and
prints, per run: wall times, flight frames and overruns, CAN frame rate and bus load,
serial bytes and line utilisation, error counters on both sides, and the largest
flight-vs-truth differences (wheel speed, SoC). JSON with ``--json``.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from tests.hil.harness import bench_process, fly

ERRORS = ("timeouts", "retries", "corrupt_frames", "garbage_bytes", "stale_replies")


def measure(bench: str, flight: str, seconds: float) -> dict[str, Any]:
    """One run's numbers."""
    with tempfile.TemporaryDirectory() as d:
        t0 = time.monotonic()
        truth, f = fly(Path(d), bench, flight, seconds)
        total = time.monotonic() - t0
    s = truth["samples"]
    t = np.array([x["t_mono_s"] for x in s])
    w = np.array([x["wheel_speed_radps"] for x in s])
    wheel_err = max(
        abs(f["devices"][f"wheel{i}"]["last_speed_radps"]
            - np.interp(f["devices"][f"wheel{i}"]["last_t_s"], t, w[:, i]))
        for i in range(3)
    )  # fmt: skip
    tb = f["devices"]["battery"]["health"]["last_reply_t_s"]
    soc_err = abs(f["telemetry"]["power.SOC"] - np.interp(tb, t, [x["battery_soc"] for x in s]))
    flight_err = {k: sum(d["health"][k] for d in f["devices"].values()) for k in ERRORS}
    bench_err = {
        k: sum(e[k] for e in truth["endpoints"].values()) for k in ("dropped", "corrupted")
    }
    return {
        "bench": bench,
        "run_wall_s": total,
        "flight_wall_s": f["wall_s"],
        "bench_wall_s": truth["wall_s"],
        "flight_frames": f["summary"]["frames"],
        "flight_overruns": f["summary"]["overruns"],
        "flight_skipped_frames": f["summary"]["skipped_frames"],
        "mode": f["summary"]["mode"],
        "firings_flight": f["telemetry"]["propulsion.FIRINGS"],
        "pulses_fired_bench": truth["emulators"]["nozzle"]["pulses_fired"],
        "can": truth["can"]["can0"],
        "serial": truth["serial"],
        "flight_error_counters": flight_err,
        "bench_injected": bench_err,
        "max_wheel_speed_error_radps": float(wheel_err),
        "soc_error": float(soc_err),
        "bench_passes_per_s": truth["passes"] / truth["wall_s"],
    }


def depth_frame_timing(baud: int, pace: bool) -> dict[str, Any]:
    """Wall time of one depth frame from the vision emulator on a pty at ``baud``."""
    from drivers.devices import VisionDriver
    from drivers.link import LinkPolicy
    from drivers.transports.serial_port import SerialByteStream

    cfg = f'[serial.vision]\ndevice = "vision"\nbaudrate = {baud}\npace = {str(pace).lower()}\n'
    policy = LinkPolicy(timeout_s=0.5, retries=2, not_responding_after=3)
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "b.toml").write_text(cfg)
        with bench_process(Path(d) / "b.toml", Path(d), []) as b:
            stream = SerialByteStream.open(b["ports"]["serial"]["vision"]["path"], baud)
            vision = VisionDriver(stream, time.monotonic, policy)
            vision.read_depth_frame()  # warm-up (first ray cast)
            t0 = time.monotonic()
            frame = vision.read_depth_frame()
            elapsed = time.monotonic() - t0
            stream.close()
    n = b["truth"]["serial"]["vision"]["bytes_from_device"] / 2
    return {"baud": baud, "paced": pace, "valid": frame.valid, "wall_s": elapsed,
            "line_s": n * 10 / baud, "bytes": n}  # fmt: skip


def markdown(runs: list[dict[str, Any]]) -> str:
    """A table of the runs."""
    rows = [
        ("wall: whole run / flight process / bench process [s]",
         lambda r: f"{r['run_wall_s']:.1f} / {r['flight_wall_s']:.1f} / {r['bench_wall_s']:.1f}"),
        ("flight frames (50 Hz) / overruns / skipped",
         lambda r: f"{r['flight_frames']} / {r['flight_overruns']} / {r['flight_skipped_frames']}"),
        ("final mode", lambda r: r["mode"]),
        ("CAN frames to / from devices", lambda r: f"{r['can']['frames_to_devices']} / "
         f"{r['can']['frames_from_devices']}"),
        ("CAN frame rate [frames/s]", lambda r: f"{r['can']['frames_per_s']:.1f}"),
        ("CAN bus load mean / peak (100 ms) [%]", lambda r: f"{100 * r['can']['bus_load']:.2f} / "
         f"{100 * r['can']['bus_load_peak']:.2f}"),
        ("CAN longest bus backlog [µs]", lambda r: f"{1e6 * r['can']['max_backlog_s']:.0f}"),
        ("vision bytes to / from device, line use from device [%]",
         lambda r: f"{r['serial']['vision']['bytes_to_device']} / "
         f"{r['serial']['vision']['bytes_from_device']}, "
         f"{100 * r['serial']['vision']['utilisation_from_device']:.3f}"),
        ("UHF bytes to radio, line use [%]",
         lambda r: f"{r['serial']['uhf']['bytes_to_device']}, "
         f"{100 * r['serial']['uhf']['utilisation_to_device']:.2f}"),
        ("injected at the bench: dropped / corrupted",
         lambda r: f"{r['bench_injected']['dropped']} / {r['bench_injected']['corrupted']}"),
        ("flight counters: timeouts / retries / corrupt / garbage B / stale",
         lambda r: " / ".join(str(r["flight_error_counters"][k]) for k in ERRORS)),
        ("thruster pulses: flight count / chip count",
         lambda r: f"{r['firings_flight']} / {r['pulses_fired_bench']}"),
        ("max abs(wheel speed − truth) [rad/s]",
         lambda r: f"{r['max_wheel_speed_error_radps']:.4f}"),
        ("abs(SoC − truth)", lambda r: f"{r['soc_error']:.5f}"),
        ("bench loop passes per s", lambda r: f"{r['bench_passes_per_s']:.0f}"),
    ]  # fmt: skip
    head = "| | " + " | ".join(r["bench"] for r in runs) + " |"
    lines = [head, "|---" * (len(runs) + 1) + "|"]
    for name, fmt in rows:
        lines.append(f"| {name} | " + " | ".join(fmt(r) for r in runs) + " |")
    return "\n".join(lines)


def main() -> int:
    runs = [
        measure("bench.toml", "flight.toml", 10.0),
        measure("bench_faults.toml", "flight_faults.toml", 10.0),
    ]
    frames = [depth_frame_timing(b, p) for b, p in ((115200, True), (921600, True),
                                                     (921600, False))]  # fmt: skip
    if "--json" in sys.argv:
        print(json.dumps({"runs": runs, "depth_frames": frames}, indent=1, default=str))
        return 0
    print(markdown(runs))
    print()
    print("| vision pty | bytes per frame | 8N1 line time [ms] | measured [ms] |")
    print("|---|---|---|---|")
    for f in frames:
        pace = "paced" if f["paced"] else "unpaced"
        print(
            f"| {f['baud']} baud, {pace} | {f['bytes']:.0f} | {1e3 * f['line_s']:.1f} | "
            f"{1e3 * f['wall_s']:.1f} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
