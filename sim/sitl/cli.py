"""``bolas sitl [SCENE] --out DIR …`` and ``bolas bench sitl``.

The SITL run is a check: ``"ok": false`` (exit 1) when the mission failed what it checks
(not captured, no drag device inflated, the plant stopped on a guard, or no flight
software); a bad scene, fault flag or option is bad input (exit 2).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def cmd_sitl(args: argparse.Namespace) -> dict[str, Any]:
    """Fly the mission of SPEC.md §1 in simulation (see ``sim.sitl.runner``)."""
    from pydantic import ValidationError

    from sim.scenes.loader import describe_validation
    from sim.sitl.config import parse_fault
    from sim.sitl.runner import SitlRun

    faults = tuple(parse_fault(f) for f in args.fault or [])
    procedure = Path(args.procedure) if args.procedure else None
    if procedure is not None and not procedure.is_file():
        what = "a folder, not a file" if procedure.is_dir() else "no such file"
        raise FileNotFoundError(f"--procedure {str(procedure)!r}: {what}")
    try:
        cfg = _config(args, faults, procedure)
    except ValidationError as error:
        raise ValueError(describe_validation("bolas sitl", error, OPTION_OF_FIELD)) from None
    out = Path(args.out)
    forwarder = None
    if args.yamcs:  # before anything runs: an unreachable Yamcs is an error, exit 2
        from ground.yamcs.link import (
            YamcsTcBridge,
            YamcsTmForwarder,
            check_reachable,
            parse_endpoint,
        )

        endpoint = parse_endpoint(args.yamcs, args.yamcs_tm_port)
        check_reachable(endpoint)
        forwarder = YamcsTmForwarder(endpoint)
        if not forwarder.wait_connected(60.0):
            forwarder.close()
            raise ValueError(
                f"Yamcs at {endpoint.url} did not connect its TM link to port "
                f"{endpoint.tm_port} within 60 s (see bolas ground yamcs --tm-port)"
            )
    try:
        run = SitlRun(cfg, out, progress=not args.quiet)
    except ValidationError as error:  # the scene's own fields
        raise ValueError(describe_validation(f"scene {args.scene!r}", error)) from None
    if forwarder is not None:
        run.ground.station.forwarders.append(forwarder)
        bridge = YamcsTcBridge(args.yamcs_tc_port, run.ground.station.dictionary)
        send = run.ground.station_link.send_command
        run.ground.consoles.append(lambda t_s: bridge.pump(t_s, send))
    summary = run.run()
    if forwarder is not None:
        forwarder.flush()
        forwarder.close()
    keep = ("ok", "failures", "end_reason", "scene", "scene_name", "scene_sha256",
            "flight_software", "captured", "latched_modules", "peak_tension_n",
            "lost_modules", "map_coverage", "inflated_modules", "ballistic_coefficient_after",
            "predicted_lifetime_years", "phases", "safe_reasons", "sim_s", "wall_s",
            "real_time_factor")  # fmt: skip
    truth = {k: v for k, v in summary["map"].items() if k != "per_module"}
    fdir = summary["fdir"]["faults"]
    return {**{k: summary[k] for k in keep}, "map": truth, "fdir": fdir, "out": str(out)}


#: SitlConfig field → the option that sets it (for error messages)
OPTION_OF_FIELD = {
    "seed": "--seed", "coast_s": "--coast", "mapping_s": "--mapping",
    "disposal_s": "--disposal", "max_s": "--max-s", "capture_timeout_s": "--capture-timeout",
    "required_coverage": "--required-coverage", "flight_params": "--param",
    "procedure": "--procedure", "faults": "--fault", "start": "--start",
}  # fmt: skip


def _config(args: argparse.Namespace, faults: tuple[Any, ...], procedure: Path | None) -> Any:
    """The run's ``SitlConfig`` from the options (pydantic ``ValidationError`` if bad)."""
    from sim.sitl.config import SitlConfig

    return SitlConfig(
        scene=args.scene,
        seed=args.seed,
        start=args.start,
        coast_s=args.coast,
        mapping_s=args.mapping,
        disposal_s=args.disposal,
        max_s=args.max_s,
        capture_timeout_s=args.capture_timeout,
        faults=faults,
        procedure=procedure,
        plots=not args.no_plots,
        flight="harness" if args.harness else "auto",
        flight_params=parse_params(args.param),
        required_coverage=args.required_coverage,
    )


def parse_params(items: list[str]) -> dict[str, Any]:
    """``NAME=VALUE`` flags → ``{NAME: value}`` (VALUE as JSON: a number or true/false);
    ValueError naming the flag otherwise. Range and type are checked by the flight
    software's parameter table when the modules boot."""
    import json

    out: dict[str, Any] = {}
    for item in items:
        name, sep, raw = item.partition("=")
        if not sep or name.count(".") != 1 or not all(name.split(".")):
            raise ValueError(f"--param {item!r}: expected component.NAME=VALUE")
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            raise ValueError(f"--param {item!r}: VALUE must be a number, true or false") from None
        if not isinstance(value, int | float | bool):
            raise ValueError(f"--param {item!r}: VALUE must be a number, true or false")
        out[name] = value
    return out


def cmd_bench(args: argparse.Namespace) -> dict[str, Any]:
    """Real-time factor of the tether-free phases, ours and Basilisk's, side by side."""
    from sim.sitl.bench import run_bench

    result = run_bench(sim_s=args.seconds, repeats=args.repeats, basilisk=not args.no_basilisk)
    if args.out:
        import json

        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "sitl_bench.json").write_text(json.dumps(result, indent=2))
    return result


def register(top: argparse._SubParsersAction, bench: argparse._SubParsersAction) -> None:
    """The ``sitl`` group and ``bolas bench sitl``."""
    p = top.add_parser("sitl", help="software-in-the-loop mission: 3 flight instances + plant")
    p.add_argument("scene", nargs="?", default="capture-spin",
                   help="built-in scene or TOML (default capture-spin)")  # fmt: skip
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of every random stream (noise, link loss); default 0")  # fmt: skip
    p.add_argument("--procedure", default=None, help="ground procedure (TOML) to run")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="flight parameter for every module, e.g. capture.CAPTURE_RANGE_M=3 "
                   "(over the scene's [flight] params; repeatable)")  # fmt: skip
    p.add_argument(
        "--fault",
        action="append",
        default=[],
        help="lose-module=ID@T | radio-outage=T0-T1 | wheel-stuck=ID[:AXIS][@T] | "
        "nozzle-stuck-open=ID[@T] | nozzle-dead=ID | battery-cell=ID[@T] | "
        "tether-break=ID@T | tether-slack=ID@T | tether-snag=ID@T | crosslink-impostor=T | "
        "crosslink-replay=T",
    )
    p.add_argument(
        "--start",
        choices=("deploy", "latched"),
        default="deploy",
        help="deploy: fly the whole mission; latched: modules start latched",
    )
    p.add_argument("--coast", type=float, default=20.0, help="s of flight before the scene's "
                   "initial state (STOWED … APPROACH)")  # fmt: skip
    p.add_argument("--mapping", type=float, default=600.0, help="flight MAPPING_MAX_S, s")
    p.add_argument("--disposal", type=float, default=600.0,
                   help="s to watch disposal once every live module inflated")  # fmt: skip
    p.add_argument("--max-s", type=float, default=3600.0, help="cap on the run, s")
    p.add_argument("--required-coverage", type=float, default=None, metavar="FRACTION",
                   help="map coverage of the true surface the run must reach "
                   "(default: the scene's [mapping] required_coverage)")  # fmt: skip
    p.add_argument("--capture-timeout", type=float, default=10.0,
                   help="s after the hand-over to latch every module")  # fmt: skip
    p.add_argument("--no-plots", action="store_true", help="write no PNG plots (faster)")
    p.add_argument("--harness", action="store_true",
                   help="driver harness instead of the flight apps (plumbing check)")  # fmt: skip
    p.add_argument(
        "--yamcs",
        default=None,
        metavar="URL",
        help="stream every downlinked packet live to Yamcs (its HTTP API URL, "
        "e.g. http://127.0.0.1:8090; see bolas ground yamcs)",
    )
    p.add_argument(
        "--yamcs-tm-port",
        type=int,
        default=10015,
        help="TCP port the Yamcs TM data link connects to",
    )
    p.set_defaults(handler=cmd_sitl)

    b = bench.add_parser("sitl", help="SITL tether-free phases: real-time factor vs Basilisk")
    b.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per run")
    b.add_argument("--repeats", type=int, default=1, help="runs of each side (best is kept)")
    b.add_argument("--no-basilisk", action="store_true", help="ours only (no bsk installed)")
    b.add_argument("--out", default=None, help="folder for sitl_bench.json")
    b.set_defaults(handler=cmd_bench)
