"""``bolas fsw run --config FLIGHT.toml``: the flight main (wall clock, real transports).

The lead wires it from ``fsw/cli.py``'s ``register`` with ``register_run(sub)``, ``sub``
being the ``bolas fsw`` subparsers. ``--check`` validates the configuration and exits
without opening a port; ``--seconds`` stops after that long (default: run until
SIGINT/SIGTERM); ``--realtime`` asks for SCHED_FIFO (``fsw.core.realtime``);
``--param NAME=VALUE`` (repeatable; VALUE as JSON, else a string) sets a parameter
before the first frame, checked against its declared type and range; ``--telemetry-out
FILE`` writes, at exit, the summary, the telemetry snapshot, each driver's link health
and the event log as JSON (``FlightModule.report``).
"""

from __future__ import annotations

import argparse
import json
import signal
from pathlib import Path
from typing import Any


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Build the module from ``--config`` and run it on the monotonic clock."""
    from fsw.core.clock import MonotonicClock
    from fsw.flight.config import FlightConfig

    config = FlightConfig.from_toml(args.config)
    if args.seconds is not None and not args.seconds > 0:
        raise ValueError(f"--seconds = {args.seconds!r}: expected > 0")
    overrides = parse_params(getattr(args, "param", None) or [])
    summary: dict[str, Any] = {"config": str(args.config), "module": config.core.module_id}
    if args.check:
        return {**summary, "ok": True, "checked": True}
    from fsw.flight.module import build_module

    if args.realtime:
        from fsw.core.realtime import enter_realtime

        summary["realtime"] = str(enter_realtime())
    clock = MonotonicClock()
    module = build_module(config, clock=clock)
    for name, value in overrides:
        try:
            module.core.parameters.set(name, value)
        except ValueError as error:
            module.close()
            raise ValueError(f"--param {name}={value!r}: {error}") from error
    stop = {"flag": False}

    def _stop(signum: int, frame: Any) -> None:
        stop["flag"] = True
        module.core.scheduler.stop()

    old = {s: signal.signal(s, _stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        until = None if args.seconds is None else clock.now_ns() + round(args.seconds * 1e9)
        min_frames = getattr(args, "min_frames", 0)
        frames = 0
        while not stop["flag"]:
            batch = max(1, min_frames - frames) if min_frames else 1_000_000
            n = module.core.run(until_ns=until, frames=None if until else batch)
            frames += n
            if until is not None and module.next_frame_ns >= until:
                if frames >= min_frames:
                    break
                until = None  # on a busy machine: go on until the frames asked for ran
            if until is None and frames >= min_frames > 0:
                break
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        module.close()
    sched = module.core.scheduler
    result = {
        **summary,
        "ok": True,
        "frames": frames,
        "mode": module.mode.value,
        "overruns": sched.overruns,
        "skipped_frames": sched.skipped_frames,
        "faults": sched.faults,
        "link": module.link.counters() if module.link else {},
    }
    if getattr(args, "telemetry_out", None):
        report = {"summary": result, **module.report()}
        Path(args.telemetry_out).write_text(json.dumps(report, indent=1, default=str) + "\n")
    return result


def parse_params(items: list[str]) -> list[tuple[str, Any]]:
    """``NAME=VALUE`` strings → (name, value); VALUE is JSON where it parses, else text."""
    out: list[tuple[str, Any]] = []
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise ValueError(f"--param {item!r}: expected NAME=VALUE")
        try:
            value: Any = json.loads(text)
        except json.JSONDecodeError:
            value = text
        out.append((name, value))
    return out


def register_run(fsw_subparsers: argparse._SubParsersAction) -> None:
    """Add ``run`` to the ``bolas fsw`` group."""
    p = fsw_subparsers.add_parser("run", help="run the flight software of one module")
    p.add_argument("--config", required=True, help="flight configuration TOML")
    p.add_argument("--seconds", type=float, default=None, help="stop after this long [s]")
    p.add_argument(
        "--min-frames",
        type=int,
        default=0,
        help="with --seconds: keep running until at least this many frames ran (so a run on "
        "a loaded machine still covers the same flight)",
    )
    p.add_argument("--check", action="store_true", help="validate the configuration only")
    p.add_argument("--realtime", action="store_true", help="SCHED_FIFO (needs CAP_SYS_NICE)")
    p.add_argument(
        "--param", action="append", default=[], metavar="NAME=VALUE", help="set a parameter"
    )
    p.add_argument("--telemetry-out", default=None, help="write the run's report (JSON) here")
    p.set_defaults(handler=run)
