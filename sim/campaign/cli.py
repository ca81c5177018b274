"""``bolas campaign``: Monte Carlo capture envelopes (see ``sim/campaign/README.md``).

    bolas campaign SCENE --vary "target.spin_deg_s=uniform(0,10)" \\
        --vary "approach.speed_m_s=uniform(1,20)" --runs N [--seed S] \\
        [--workers K | --scheduler tcp://HOST:PORT] --out DIR
    bolas campaign SCENE ... --out DIR --case I      # re-run case I alone, compare
    bolas campaign --rerun DIR --case I              # the same from the stored spec
    bolas bench campaign                             # cases per minute, 1 and 2 workers

A finished campaign (every case on disk) exits 0 whatever its capture rate; an
interrupted one exits 1 (rerun the same command to resume); bad input exits 2. A re-run
case that does not reproduce its record exits 1.

``bolas campaign rerun DIR --case I`` (the folder after a scene named "rerun") is the
old spelling of ``--rerun DIR``: it still works, with a deprecation warning on stderr.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path
from typing import Any

from sim.scenes.overrides import parse_overrides

log = logging.getLogger("bolas.campaign")

#: options that describe a campaign to run, so have no place beside ``--rerun``
SPEC_OPTIONS = ("scene", "vary", "runs", "seed", "workers", "scheduler", "out", "set",
                "horizon")  # fmt: skip
DEPRECATED_RERUN = (
    "'bolas campaign rerun DIR' is deprecated and will go: use 'bolas campaign --rerun DIR'"
)


def _spec(args: argparse.Namespace, folder: Path) -> Any:
    from sim.campaign.engine import build_spec

    base = parse_overrides(args.set)
    if args.horizon is not None:
        base["horizon_s"] = args.horizon
    return build_spec(
        args.scene,
        args.vary or [],
        runs=args.runs,
        seed=args.seed,
        base_overrides=base,
        runner=args.runner,
        folder=folder,
    )


def cmd_campaign(args: argparse.Namespace) -> dict[str, Any]:
    from sim.campaign import engine, store

    if args.scene == "rerun" and args.dir is not None and args.rerun is None:
        log.warning(DEPRECATED_RERUN)
        args.rerun, args.scene, args.dir = args.dir, None, None
    if args.rerun is not None:
        return _rerun(args)
    if args.dir is not None:
        raise ValueError(
            f"unexpected argument {args.dir!r}: give the folder with --out "
            "(to re-run a case of a stored campaign: --rerun DIR --case I)"
        )
    if args.scene is None:
        raise ValueError("SCENE: required (a built-in scene name or a TOML path), "
                         "unless --rerun DIR")  # fmt: skip
    if args.scene == "rerun" and not Path(args.scene).exists():
        raise ValueError("'rerun' is not a scene: to re-run a case, --rerun DIR --case I")
    if args.out is None:
        raise ValueError("--out: required (the campaign folder; a rerun resumes it)")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers: expected a positive number, got {args.workers}")
    folder = Path(args.out)
    spec = _spec(args, folder)
    if args.case is not None:
        if store.read_spec(folder) is None:
            from sim.campaign.plan import Plan
            from sim.campaign.runners import execute_case

            c = Plan(spec).case(args.case)
            record = execute_case(spec.runner, spec.scene_table, c.index, c.seed, c.params,
                                  c.overrides)  # fmt: skip
            return {"ok": True, "recorded": False, **record}
        return engine.rerun_case(folder, args.case, given=spec)
    try:
        return engine.run_campaign(
            spec, folder, workers=args.workers, scheduler=args.scheduler,
            progress=not args.quiet,
        )  # fmt: skip
    except KeyboardInterrupt as interrupt:
        done = len(store.load_cases(folder))
        return {
            "ok": False,
            "interrupted": True,
            "campaign": str(folder),
            "cases_done": done,
            "runs": spec.runs,
            "message": str(interrupt) or f"interrupted with {done} of {spec.runs} cases on disk",
        }


def _rerun(args: argparse.Namespace) -> dict[str, Any]:
    """``--rerun DIR --case I``: case I of the campaign stored in DIR, from its stored
    spec, compared with its record (``ok`` false when it does not reproduce)."""
    from sim.campaign import engine

    if args.case is None:
        raise ValueError(f"--rerun {args.rerun}: --case I required (the case to re-run)")
    given = [f"--{name}" if name != "scene" else f"SCENE {args.scene!r}"
             for name in SPEC_OPTIONS if getattr(args, name) is not None]  # fmt: skip
    if given:
        raise ValueError(f"--rerun {args.rerun}: the stored spec is used; drop {', '.join(given)}")
    return engine.rerun_case(Path(args.rerun), args.case)


def cmd_bench(args: argparse.Namespace) -> dict[str, Any]:
    from sim.campaign.bench import cases_per_minute

    return cases_per_minute(
        runs=args.runs,
        horizon_s=args.horizon,
        scene=args.scene,
        overrides=parse_overrides(args.set),
    )


def register(top: Any, bench: Any) -> None:
    p = top.add_parser(
        "campaign",
        help="Monte Carlo campaign: capture rate, failure causes and envelope of a scene",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "scene",
        nargs="?",
        default=None,
        help="built-in scene name or TOML path (none with --rerun)",
    )
    p.add_argument("dir", nargs="?", default=None, help=argparse.SUPPRESS)  # old 'rerun DIR'
    p.add_argument(
        "--rerun",
        default=None,
        metavar="DIR",
        help="re-run --case I of the campaign stored in DIR, from its stored spec, "
        "and compare it with its record",
    )
    p.add_argument(
        "--vary",
        action="append",
        metavar="NAME=DIST(ARGS)",
        help="a dispersion: uniform(low,high), normal(mu,sigma), choice(a,b,...) or "
        "grid(start,stop,num) on a dotted scene path (target.mass_kg, "
        "target.omega_T_deg_s[2]) or an alias (target.spin_deg_s, approach.speed_m_s, "
        "approach.distance_m); repeatable",
    )
    p.add_argument("--runs", type=int, default=None, help="number of cases")
    p.add_argument(
        "--seed", type=int, default=None, help="campaign seed (default: stored or fresh)"
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=int, default=None, help="local processes (default: all cores)"
    )
    where.add_argument(
        "--scheduler", default=None, help="Dask scheduler address, e.g. tcp://10.0.0.1:8786"
    )
    p.add_argument("--out", default=None, help="campaign folder (resumed if it exists)")
    p.add_argument("--case", type=int, default=None, help="re-run this case alone and compare")
    p.add_argument("--set", default=None, help="JSON scene overrides for every case")
    p.add_argument("--horizon", type=float, default=None, help="override horizon_s (s)")
    p.add_argument(
        "--runner",
        default="sim.campaign.runners:physics_case",
        help="case runner 'module:function' (default: the plant physics)",
    )
    p.set_defaults(handler=cmd_campaign)

    b = bench.add_parser("campaign", help="campaign throughput: cases per minute, 1 and 2 workers")
    b.add_argument("--runs", type=int, default=8, help="cases per measurement (default 8)")
    b.add_argument("--horizon", type=float, default=None, help="horizon_s (default: scene's)")
    b.add_argument("--scene", default="capture-spin", help="scene (default capture-spin)")
    b.add_argument("--set", default=None, help="JSON scene overrides for every case")
    b.set_defaults(handler=cmd_bench)
