"""The flight process of the HIL test: ``bolas fsw run`` unchanged, plus a telemetry file.

``python tests/hil/flight_main.py --config FLIGHT.toml --seconds S --telemetry-out FILE
[--param app.NAME=VALUE ...]`` calls ``fsw.flight.cli.run`` (the handler of ``bolas fsw
run``: MonotonicClock, real transports from the config) with ``build_module`` wrapped so
that the module it builds is kept and the ``--param`` overrides are set before its first
frame. After the run: the summary of ``bolas fsw run``, the telemetry snapshot, each
driver's link counters (``hal.health.DeviceHealth``), the wheels' last telemetry and the
events, as JSON. Times are flight-clock seconds = CLOCK_MONOTONIC (the bench's clock).

(What ``fsw/flight/cli.py`` would need to make this wrapper unnecessary: a
``--telemetry-out FILE`` option writing this same dict, and ``--param NAME=VALUE``.)
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from typing import Any


def _value(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def _health(driver: Any) -> dict[str, Any]:
    h = dataclasses.asdict(driver.health)
    h["state"] = str(h["state"].value)
    h["last_fault"] = str(h["last_fault"].value)
    return h


def main(argv: list[str] | None = None) -> int:
    import fsw.flight.module as module_mod
    from fsw.flight.cli import run

    ap = argparse.ArgumentParser(prog="flight_main")
    ap.add_argument("--config", required=True)
    ap.add_argument("--seconds", type=float, required=True)
    ap.add_argument("--telemetry-out", required=True)
    ap.add_argument("--param", action="append", default=[], help="app.NAME=VALUE")
    args = ap.parse_args(argv)
    params = []
    for p in args.param:
        name, sep, value = p.partition("=")
        if not sep:
            ap.error(f"--param {p!r}: expected NAME=VALUE")
        params.append((name, _value(value)))

    built: list[Any] = []
    original = module_mod.build_module

    def build(*a: Any, **k: Any) -> Any:
        m = original(*a, **k)
        for name, value in params:
            m.core.parameters.set(name, value)
        built.append(m)
        return m

    module_mod.build_module = build
    summary = run(
        argparse.Namespace(config=args.config, seconds=args.seconds, check=False, realtime=False)
    )
    m = built[0]
    devices: dict[str, Any] = {}
    for name, drv in m.devices.items():
        if drv is None:
            continue
        if isinstance(drv, tuple):
            for i, w in enumerate(drv):
                t = w.last_telemetry
                devices[f"wheel{i}"] = {
                    "health": _health(w),
                    "last_speed_radps": None if t is None else t.speed_radps,
                    "last_t_s": None if t is None else t.t_s,
                }
        else:
            devices[name] = {"health": _health(drv)}
    out = {
        "summary": summary,
        "telemetry": m.telemetry(),
        "devices": devices,
        "events": [
            {"t_s": e.t_ns * 1e-9, "component": e.component, "name": e.name, "text": e.text}
            for e in m.core.events.records()
        ],
    }
    with open(args.telemetry_out, "w") as f:
        json.dump(out, f, indent=1, default=str)
    print(json.dumps(summary, default=str))
    return 0 if summary.get("ok") else 1


if __name__ == "__main__":
    sys.exit(main())
