"""Driver-path benchmark: µs per driver call through ``sim.devices.InMemoryRig``.

Run: ``.venv/bin/python benchmarks/drivers.py --json`` (``--rounds``, ``--scale``).
Side by side with an older tree: ``--baseline DIR`` where ``DIR`` holds the packages
``hal``, ``drivers`` and ``sim`` of the reference version (for instance
``git archive <commit> hal drivers sim | tar -x -C DIR``); each round then runs the same
measurements once in a subprocess on ``DIR`` and once here, alternately, so a change in
machine load affects both alike, and the report gives both medians and their ratio.

What is measured: CPU time of this process (``time.process_time_ns``: on a shared, loaded
machine the wall clock also counts the time other processes hold the cores), µs per call,
median over ``rounds`` rounds of ``n`` calls each. Every call goes the whole way: driver
encode → in-memory transport → device endpoint decode → emulator → endpoint encode →
transport → driver decode, CRC and range checks → reading object.

``imu_read``            ``ImuDriver.read`` (CAN FD IMU_REQ → IMU_TLM)
``wheel_telemetry``     ``ReactionWheelDriver.read_telemetry`` (wheel 0)
``wheel_command``       ``ReactionWheelDriver.set_torque_nm`` (wheel 0)
``battery_telemetry``   ``BatteryDriver.read_telemetry`` (two exchanges)
``valve_telemetry``     ``ValveDriver.read_telemetry``
``nozzle_telemetry``    ``NozzleDriver.read_telemetry``
``magnetorquer_command````MagnetorquerDriver.set_dipole_am2``
``magnetorquer_telemetry`` ``MagnetorquerDriver.read_telemetry``
``vision_pose``         ``VisionDriver.read_pose`` (COBS + CRC-16)
``radio_status``        ``RadioDriver.read_status`` (KISS + SMACK)
``depth_frame``         ``VisionDriver.read_depth_frame`` (64 × 48, 26 chunks + start)
``module_tick``         one 50 Hz tick of one module: IMU read, three wheel torque
                        commands, battery, valve and nozzle telemetry, magnetorquer
                        command, vision pose, radio status (11 exchanges, 10 devices)
``module_tick_with_step`` the same plus ``rig.prepare(0.02)``, the standalone plant's
                        ``advance(0.02)`` and ``rig.advance()`` (device models stepped)
``adcs_frame_with_step`` what a 50 Hz attitude frame touches (the SITL's every-frame
                        devices; battery, valve, nozzle, vision run at 1 Hz there): IMU
                        read, three wheel torque commands, three wheel telemetry reads,
                        radio ``receive_packets`` (nothing pending), then the rig step
``radio_receive_idle``  ``RadioDriver.receive_packets`` with nothing pending
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

DT_S = 0.02


def _setup() -> tuple[Any, Any, Any]:
    import numpy as np

    from sim.devices.plant import StandalonePlant
    from sim.devices.rig import InMemoryRig

    plant = StandalonePlant()
    rig = InMemoryRig(plant)
    d = rig.drivers(clock=plant.t_s)
    dipole = np.array([0.01, -0.02, 0.005])
    return plant, rig, (d, dipole)


def operations() -> dict[str, tuple[Callable[[], Any], int]]:
    """Name → (callable, calls per round at scale 1)."""
    plant, rig, (d, dipole) = _setup()
    w0 = d.wheels[0]

    def tick() -> None:
        d.imu.read()
        for w in d.wheels:
            w.set_torque_nm(1.0e-4)
        d.battery.read_telemetry()
        d.valve.read_telemetry()
        d.nozzle.read_telemetry()
        d.magnetorquer.set_dipole_am2(dipole)
        d.vision.read_pose()
        d.radio.read_status()

    def tick_with_step() -> None:
        tick()
        rig.prepare(DT_S)
        plant.advance(DT_S)
        rig.advance()

    def adcs_frame() -> None:
        d.imu.read()
        for w in d.wheels:
            w.set_torque_nm(1.0e-4)
        for w in d.wheels:
            w.read_telemetry()
        d.radio.receive_packets()
        rig.prepare(DT_S)
        plant.advance(DT_S)
        rig.advance()

    def check(ok: bool, what: str) -> None:
        if not ok:
            raise RuntimeError(f"benchmark precondition failed: {what}")

    # the measured calls must really succeed
    check(d.imu.read().valid, "IMU read valid")
    check(w0.read_telemetry().valid, "wheel telemetry valid")
    check(w0.set_torque_nm(1.0e-4).ok, "wheel command ok")
    check(d.battery.read_telemetry().valid, "battery telemetry valid")
    check(d.valve.read_telemetry().valid, "valve telemetry valid")
    check(d.nozzle.read_telemetry().valid, "nozzle telemetry valid")
    check(d.magnetorquer.set_dipole_am2(dipole).ok, "magnetorquer command ok")
    check(d.magnetorquer.read_telemetry().valid, "magnetorquer telemetry valid")
    check(d.vision.read_pose().valid, "vision pose valid")
    check(d.radio.read_status().valid, "radio status valid")
    check(d.vision.read_depth_frame().valid, "depth frame valid")

    return {
        "imu_read": (d.imu.read, 400),
        "wheel_telemetry": (w0.read_telemetry, 400),
        "wheel_command": (lambda: w0.set_torque_nm(1.0e-4), 400),
        "battery_telemetry": (d.battery.read_telemetry, 200),
        "valve_telemetry": (d.valve.read_telemetry, 400),
        "nozzle_telemetry": (d.nozzle.read_telemetry, 400),
        "magnetorquer_command": (lambda: d.magnetorquer.set_dipole_am2(dipole), 400),
        "magnetorquer_telemetry": (d.magnetorquer.read_telemetry, 400),
        "vision_pose": (d.vision.read_pose, 400),
        "radio_status": (d.radio.read_status, 400),
        "depth_frame": (d.vision.read_depth_frame, 20),
        "module_tick": (tick, 40),
        "module_tick_with_step": (tick_with_step, 40),
        "adcs_frame_with_step": (adcs_frame, 80),
        "radio_receive_idle": (d.radio.receive_packets, 400),
    }


def one_round(scale: float) -> dict[str, float]:
    """µs per call of every operation, one round."""
    out: dict[str, float] = {}
    for name, (fn, n) in operations().items():
        n = max(1, int(n * scale))
        fn()  # warm
        t0 = time.process_time_ns()
        for _ in range(n):
            fn()
        out[name] = (time.process_time_ns() - t0) / n / 1000.0
    return out


def _baseline_round(tree: Path, scale: float) -> dict[str, float]:
    env = dict(os.environ, BOLAS_BENCH_TREE=str(tree))
    cmd = [sys.executable, __file__, "--one-round", "--scale", str(scale)]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True, cwd=tree)
    result: dict[str, float] = json.loads(done.stdout)
    return result


def run(rounds: int = 5, scale: float = 1.0, baseline: Path | None = None) -> dict[str, Any]:
    """The report (see module docstring)."""
    cur: list[dict[str, float]] = []
    ref: list[dict[str, float]] = []
    for _ in range(rounds):
        if baseline is not None:
            ref.append(_baseline_round(baseline, scale))
        cur.append(one_round(scale))
    names = list(cur[0])
    report: dict[str, Any] = {
        "unit": "cpu_us_per_call",
        "rounds": rounds,
        "scale": scale,
        "current": {k: round(statistics.median(r[k] for r in cur), 2) for k in names},
    }
    if baseline is not None:
        report["baseline_tree"] = str(baseline)
        report["baseline"] = {k: round(statistics.median(r[k] for r in ref), 2) for k in names}
        report["speedup"] = {
            k: round(report["baseline"][k] / report["current"][k], 2) for k in names
        }
    tick = report["current"]["module_tick_with_step"]
    # three modules at 50 Hz: CPU seconds of the driver path per simulated second
    report["three_modules_50hz_driver_cpu_s_per_sim_s"] = round(3 * 50 * tick * 1e-6, 4)
    report["driver_only_real_time_factor_bound"] = round(1.0 / (3 * 50 * tick * 1e-6), 1)
    report["ok"] = True
    return report


def main(argv: list[str] | None = None) -> int:
    """Command line (see module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the report as JSON")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--scale", type=float, default=1.0, help="multiply the calls per round")
    ap.add_argument("--baseline", type=Path, default=None, help="reference tree (see above)")
    ap.add_argument("--one-round", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one_round:
        print(json.dumps(one_round(args.scale)))
        return 0
    if args.rounds < 1 or args.scale <= 0:
        raise SystemExit("--rounds must be >= 1 and --scale > 0")
    report = run(args.rounds, args.scale, args.baseline)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        for k, v in report["current"].items():
            extra = ""
            if "baseline" in report:
                extra = f"   baseline {report['baseline'][k]:9.1f}   ×{report['speedup'][k]:.1f}"
            print(f"{k:26s} {v:9.1f} µs{extra}")
    return 0


if __name__ == "__main__":
    # this file is called drivers.py: its own folder must not shadow the package
    here = Path(__file__).resolve().parent
    sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != here]
    sys.path.insert(0, os.environ.get("BOLAS_BENCH_TREE") or str(here.parent))
    raise SystemExit(main())
