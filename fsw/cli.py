"""``bolas fsw …`` and ``bolas bench scheduler``: the flight software's commands.

``bolas fsw dictionary [--out FILE] --json`` exports the whole flight dictionary
(commands, telemetry, events, parameters with ids, types, units, ranges) for the ground
segment. It holds the core's components and every app listed in ``fsw.apps.COMPONENTS``
(a tuple of component classes: an app adds its class there and nothing else).
"""

from __future__ import annotations

import argparse
import importlib
import json
from pathlib import Path
from typing import Any


def app_components() -> tuple[type, ...]:
    """Component classes the apps declare in ``fsw.apps.COMPONENTS`` (empty until apps land)."""
    apps = importlib.import_module("fsw.apps")
    return tuple(getattr(apps, "COMPONENTS", ()))


def dictionary(args: argparse.Namespace) -> dict[str, Any]:
    from fsw.core.dictionary import Dictionary
    from fsw.core.executive import CORE_COMPONENTS

    data = Dictionary([*CORE_COMPONENTS, *app_components()]).export()
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(data, indent=2) + "\n")
    if getattr(args, "json", False):
        return data
    return _readable(data)


def _readable(data: dict[str, Any]) -> dict[str, Any]:
    """A compact, one-line-per-entry view of the dictionary for a terminal."""

    def arg_text(a: dict[str, Any]) -> str:
        rng = "" if a["min"] is None and a["max"] is None else f" [{a['min']}, {a['max']}]"
        values = f" {{{', '.join(map(str, a['values']))}}}" if "values" in a else ""
        return f"{a['name']}:{a['type']}{rng}{values}{' ' + a['units'] if a['units'] else ''}"

    return {
        "crc32": data["crc32"],
        "commands": [
            {
                "opcode": f"0x{c['opcode']:04x}",
                "name": c["name"],
                "args": ", ".join(arg_text(a) for a in c["args"]),
            }
            for c in data["commands"]
        ],
        "telemetry": [
            {"id": f"0x{t['id']:04x}", "name": t["name"], "type": t["type"], "units": t["units"]}
            for t in data["telemetry"]
        ],
        "events": [
            {"id": f"0x{e['id']:04x}", "name": e["name"], "severity": e["severity"]}
            for e in data["events"]
        ],
        "parameters": [
            {
                "id": f"0x{p['id']:04x}",
                "name": p["name"],
                "type": p["type"],
                "default": p["default"],
                "range": f"[{p['min']}, {p['max']}]",
                "units": p["units"],
            }
            for p in data["parameters"]
        ],
    }


def bench_scheduler(args: argparse.Namespace) -> dict[str, Any]:
    run_benchmark = _load_benchmark().run_benchmark
    if args.seconds <= 0:
        raise ValueError(f"--seconds = {args.seconds!r}: expected > 0")
    if args.tasks < 1 or args.frames < 1:
        raise ValueError(f"--tasks = {args.tasks}, --frames = {args.frames}: expected >= 1")
    result = run_benchmark(
        tasks=args.tasks,
        frames=args.frames,
        jitter_seconds=args.seconds,
        realtime=args.realtime,
    )
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "scheduler.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def _load_benchmark() -> Any:
    """``benchmarks/scheduler.py`` of this checkout (benchmarks/ is not an installed package)."""
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "scheduler.py"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: the scheduler benchmark needs a source checkout")
    spec = importlib.util.spec_from_file_location("bolas_bench_scheduler", path)
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


def register(top: argparse._SubParsersAction, bench: argparse._SubParsersAction) -> None:
    fsw = top.add_parser("fsw", help="flight software: dictionary, run")
    sub = fsw.add_subparsers(dest="fsw_command", metavar="COMMAND")
    d = sub.add_parser("dictionary", help="export commands, telemetry, events, parameters")
    d.add_argument("--out", default=None, help="also write the dictionary to this JSON file")
    d.set_defaults(handler=dictionary)
    from fsw.flight.cli import register_run

    register_run(sub)

    b = bench.add_parser(
        "scheduler", help="scheduler dispatch cost vs asyncio; frame-start jitter at 50 Hz"
    )
    b.add_argument("--seconds", type=float, default=10.0, help="jitter run length [s]")
    b.add_argument("--tasks", type=int, default=100, help="trivial tasks per frame")
    b.add_argument("--frames", type=int, default=2000, help="frames for the dispatch cost")
    b.add_argument(
        "--realtime",
        action="store_true",
        help="also measure jitter at SCHED_FIFO priority 50 (needs CAP_SYS_NICE)",
    )
    b.add_argument("--out", default=None, help="folder for scheduler.json")
    b.set_defaults(handler=bench_scheduler)
