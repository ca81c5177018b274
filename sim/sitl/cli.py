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
    from sim.sitl.config import SitlConfig, parse_fault
    from sim.sitl.runner import SitlRun

    faults = tuple(parse_fault(f) for f in args.fault or [])
    procedure = Path(args.procedure) if args.procedure else None
    if procedure is not None and not procedure.exists():
        raise FileNotFoundError(f"--procedure {str(procedure)!r}: no such file")
    cfg = SitlConfig(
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
    )
    out = Path(args.out)
    summary = SitlRun(cfg, out, progress=not args.quiet).run()
    keep = ("ok", "failures", "end_reason", "flight_software", "captured", "latched_modules",
            "lost_modules", "map_coverage", "inflated_modules", "ballistic_coefficient_after",
            "predicted_lifetime_years", "phases", "safe_reasons", "sim_s", "wall_s",
            "real_time_factor")  # fmt: skip
    truth = {k: v for k, v in summary["map"].items() if k != "per_module"}
    fdir = summary["fdir"]["faults"]
    return {**{k: summary[k] for k in keep}, "map": truth, "fdir": fdir, "out": str(out)}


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
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--procedure", default=None, help="ground procedure (TOML) to run")
    p.add_argument(
        "--fault",
        action="append",
        default=[],
        help="lose-module=ID@T | radio-outage=T0-T1 | wheel-stuck=ID[:AXIS][@T] | "
        "nozzle-stuck-open=ID[@T] | nozzle-dead=ID | battery-cell=ID[@T] | "
        "tether-break=ID@T | tether-slack=ID@T | tether-snag=ID@T",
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
    p.add_argument("--capture-timeout", type=float, default=10.0,
                   help="s after the hand-over to latch every module")  # fmt: skip
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--harness", action="store_true",
                   help="driver harness instead of the flight apps (plumbing check)")  # fmt: skip
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(handler=cmd_sitl)

    b = bench.add_parser("sitl", help="SITL tether-free phases: real-time factor vs Basilisk")
    b.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per run")
    b.add_argument("--repeats", type=int, default=1)
    b.add_argument("--no-basilisk", action="store_true")
    b.add_argument("--out", default=None)
    b.set_defaults(handler=cmd_bench)
