"""``bolas hil serve --config BENCH.toml``: the HIL bench server (``sim.bench.server``).

Options: ``--ports-out FILE`` (JSON: the pty slave paths and CAN channels, written once
every port is open — a client waits for it), ``--flight-template T --flight-out F``
(a flight TOML with ``${<serial port name>}`` replaced by that port's path),
``--truth-out FILE`` (JSON at exit: the plant's time series, counters, bus statistics),
``--seconds S`` (default: until SIGINT/SIGTERM).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import string
import threading
from pathlib import Path
from typing import Any


def _write_json(path: str, data: Any) -> None:
    tmp = f"{path}.tmp{os.getpid()}"
    Path(tmp).write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)  # atomic: a reader never sees half a file


def render_flight_config(template: str, ports: dict[str, Any]) -> str:
    """``template`` with ``${name}`` → the path of serial port ``name`` (ValueError naming
    a placeholder that is no serial port of the bench)."""
    paths = {name: p["path"] for name, p in ports["serial"].items()}
    try:
        return string.Template(template).substitute(paths)
    except KeyError as error:
        raise ValueError(
            f"flight template: placeholder ${{{error.args[0]}}} is no serial port of the "
            f"bench (ports: {sorted(paths)})"
        ) from None


def serve(args: argparse.Namespace) -> dict[str, Any]:
    """Open every port, serve until stopped, write the truth file."""
    from sim.bench.config import BenchConfig
    from sim.bench.server import BenchServer

    config = BenchConfig.from_toml(args.config)
    if args.seconds is not None and not args.seconds > 0:
        raise ValueError(f"--seconds = {args.seconds!r}: expected > 0")
    if (args.flight_template is None) != (args.flight_out is None):
        raise ValueError("--flight-template and --flight-out go together")
    template = None
    if args.flight_template is not None:
        try:
            template = Path(args.flight_template).read_text()
        except FileNotFoundError:
            raise ValueError(f"--flight-template {args.flight_template!r}: no such file") from None
    stop = threading.Event()

    def _stop(signum: int, frame: Any) -> None:
        stop.set()

    old = {s: signal.signal(s, _stop) for s in (signal.SIGINT, signal.SIGTERM)}
    server = BenchServer(config)
    try:
        ports = server.ports()
        if template is not None:
            Path(args.flight_out).write_text(render_flight_config(template, ports))
        if args.ports_out:
            _write_json(args.ports_out, ports)
        server.run(seconds=args.seconds, stop=stop)
        truth = server.truth()
    finally:
        server.close()
        for s, handler in old.items():
            signal.signal(s, handler)
    if args.truth_out:
        _write_json(args.truth_out, truth)
    return {
        "ok": True,
        "config": str(args.config),
        "wall_s": truth["wall_s"],
        "ports": truth["ports"],
        "serial": truth["serial"],
        "can": truth["can"],
        "endpoints": {
            k: {f: v[f] for f in ("requests", "replies_sent", "dropped", "corrupted")}
            for k, v in truth["endpoints"].items()
        },
    }


def register(top: argparse._SubParsersAction, bench: argparse._SubParsersAction) -> None:
    """Add the ``hil`` group (``bolas hil serve``)."""
    hil = top.add_parser("hil", help="hardware-in-the-loop bench")
    sub = hil.add_subparsers(dest="hil_command", required=True)
    p = sub.add_parser("serve", help="device emulators + plant on real ports, real time")
    p.add_argument("--config", required=True, help="bench configuration TOML")
    p.add_argument("--ports-out", default=None, help="write the opened ports here (JSON)")
    p.add_argument("--truth-out", default=None, help="write the plant truth here at exit")
    p.add_argument("--flight-template", default=None, help="flight TOML with ${port} paths")
    p.add_argument("--flight-out", default=None, help="where the rendered flight TOML goes")
    p.add_argument("--seconds", type=float, default=None, help="stop after this long [s]")
    p.set_defaults(handler=serve)
