"""Commands of the plant simulator: ``bolas sim run|bench|stress|scenes``, ``bolas bench peers``.

Heavy modules (numba kernels, matplotlib, mujoco) are imported inside the handlers.
A run stopped by a physics guard is a failed check (``"ok": false`` → exit 1, the message
names the cause, the time and the point); a bad scene or a step above the stability limit
is bad input (``ValueError`` → exit 2).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from sim.scenes.overrides import parse_overrides


def cmd_run(args: argparse.Namespace) -> dict[str, Any]:
    """Run one scene to its horizon and summarise it (see ``sim.physics.capture``)."""
    from sim.physics.compile import compile_scene
    from sim.physics.run import simulate
    from sim.scenes.loader import load_scene_checked

    overrides = parse_overrides(args.set)
    if args.horizon is not None:
        overrides["horizon_s"] = args.horizon
    scene = load_scene_checked(args.scene, overrides)
    if args.out:  # before the run: an --out that cannot be a folder is bad input (exit 2)
        Path(args.out).mkdir(parents=True, exist_ok=True)
    model, state = compile_scene(scene)
    result = simulate(model, state, samples=scene.output.samples, raise_on_guard=False)
    summary: dict[str, Any] = dict(result.summary)
    seg = int(result.stats[1])
    summary["peak_tension_n"] = (
        float(model.k[seg] * model.l0[seg] * max(float(result.stats[0]), 0.0)) if seg > 0 else 0.0
    )  # the kernels' strain maximum over every step (the samples may miss a spike)
    if args.out:
        from sim.viz import plots
        from sim.viz.report import physics_report

        out = Path(args.out)
        files = [*plots.snapshots(result, out, scene.output.snapshots)]
        files += plots.tension_energy(result, out)
        files.append(plots.animation(result, out, scene.output.gif_frames))
        files.append(physics_report(result, scene, summary, out / "report.html"))
        (out / "summary.json").write_text(json.dumps(_plain(summary), indent=2))
        summary["files"] = [str(f) for f in files]
    ok = result.error is None and summary["captured"] is not False
    if result.error is not None:
        summary["message"] = str(result.error)
    summary["ok"] = ok
    return summary


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if hasattr(value, "tolist"):
        return value.tolist()
    return value


def cmd_scenes(_args: argparse.Namespace) -> dict[str, Any]:
    from sim.scenes import builtin_names, load_scene

    return {name: load_scene(name).description for name in builtin_names()}


def cmd_bench(args: argparse.Namespace) -> dict[str, Any]:
    from sim.physics.bench import work_precision

    result = work_precision(quick=args.quick, accuracy=args.accuracy, members=args.members)
    if args.out:
        from sim.viz.plots import work_precision as plot

        result["plot"] = str(
            plot(result["rows"], Path(args.out), "work–precision (error vs wall time)")
        )
    return result


def cmd_stress(args: argparse.Namespace) -> dict[str, Any]:
    from sim.physics.stress import stress

    return stress(horizon_s=args.horizon, capture_horizon_s=args.capture_horizon)


def cmd_peers(args: argparse.Namespace) -> dict[str, Any]:
    from sim.peers.compare import compare

    return compare(steps=args.steps)


def register(top: Any, bench: Any) -> None:
    sim = top.add_parser("sim", help="plant simulation: run scenes, benchmarks, stress")
    sub = sim.add_subparsers(dest="sim_command", metavar="COMMAND")

    run = sub.add_parser("run", help="run a scene (built-in name or TOML path)")
    run.add_argument("scene", help="built-in scene name or path to a scene TOML file")
    run.add_argument("--out", default=None, help="folder for snapshots, plots, GIF")
    run.add_argument("--horizon", type=float, default=None, help="override horizon_s (s)")
    run.add_argument(
        "--set", default=None, help='JSON overrides, e.g. \'{"integrator": {"dt_s": 1e-5}}\''
    )
    run.set_defaults(handler=cmd_run)

    scenes = sub.add_parser("scenes", help="list the built-in scenes")
    scenes.set_defaults(handler=cmd_scenes)

    wp = sub.add_parser("bench", help="work–precision of the integrators")
    wp.add_argument("--out", default=None, help="folder for the work–precision plot")
    wp.add_argument("--quick", action="store_true", help="short horizons (for tests)")
    wp.add_argument(
        "--accuracy", action="store_true", help="add the SPEC §3.8 rows (slow: minutes)"
    )
    wp.add_argument(
        "--members", type=int, default=0, help="ensemble members per configuration (>= 32)"
    )
    wp.set_defaults(handler=cmd_bench)

    st = sub.add_parser("stress", help="stiffness, impact, node-count and penetration sweeps")
    st.add_argument("--horizon", type=float, default=60.0, help="seconds per run (default 60)")
    st.add_argument(
        "--capture-horizon",
        type=float,
        default=None,
        help="seconds per capture run (default: --horizon)",
    )
    st.set_defaults(handler=cmd_stress)

    peers = bench.add_parser("peers", help="the same tether in MuJoCo: µs per step, agreement")
    peers.add_argument("--steps", type=int, default=20000, help="steps to time per engine")
    peers.set_defaults(handler=cmd_peers)
