"""Commands of the plant simulator: ``bolas sim run|bench|stress|scenes``, ``bolas bench peers``.

Heavy modules (numba kernels, matplotlib, mujoco) are imported inside the handlers.
A run stopped by a physics guard is a failed check (``"ok": false`` → exit 1, the message
names the cause, the time and the point); a bad scene or a step above the stability limit
is bad input (``ValueError`` → exit 2).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from sim.scenes.overrides import parse_overrides


def cmd_run(args: argparse.Namespace) -> dict[str, Any]:
    """Run one scene to its horizon and summarise it (see ``sim.physics.capture``).

    Progress goes to stderr (``sim.progress``: simulated seconds done, rate, ETA; a
    whole flushed line every ``--progress-every`` wall seconds in a pipe), ``-q`` silences
    it. ``wall_s`` is the whole command, scene load to the last file written; ``wall``
    splits it [s]: ``compile_s`` (scene load and compile), ``warm_up_s`` (the numba
    kernels compiled, or loaded from their cache), ``run_s`` (the plant run with its
    samples), of it ``integrate_s`` (the integration steps alone: the summary's
    ``wall_s`` before it covered the whole command), and ``outputs_s`` (plots, GIF,
    report, summary.json)."""
    from sim.physics.compile import compile_scene
    from sim.physics.run import simulate, warm_up
    from sim.progress import Progress
    from sim.scenes.loader import load_scene_checked

    t0 = time.perf_counter()
    overrides = parse_overrides(args.set)
    if args.horizon is not None:
        overrides["horizon_s"] = args.horizon
    scene = load_scene_checked(args.scene, overrides)
    if args.out:  # before the run: an --out that cannot be a folder is bad input (exit 2)
        Path(args.out).mkdir(parents=True, exist_ok=True)
    bar = Progress(scene.horizon_s, "sim s", "sim run", enabled=not args.quiet,
                   every_s=args.progress_every)  # fmt: skip
    bar.message(f"sim run: scene {scene.name!r}: compiling")
    model, state = compile_scene(scene)
    t_compiled = time.perf_counter()
    bar.message("sim run: kernels (numba: compiled once, then cached)")
    warm_up(model, state)
    t_warm = time.perf_counter()
    with _watching(state, bar):
        result = simulate(model, state, samples=scene.output.samples, raise_on_guard=False)
    t_run = time.perf_counter()
    bar.close("integrated")
    summary: dict[str, Any] = dict(result.summary)
    seg = int(result.stats[1])
    summary["peak_tension_n"] = (
        float(model.k[seg] * model.l0[seg] * max(float(result.stats[0]), 0.0)) if seg > 0 else 0.0
    )  # the kernels' strain maximum over every step (the samples may miss a spike)
    wall = {"compile_s": t_compiled - t0, "warm_up_s": t_warm - t_compiled,
            "run_s": t_run - t_warm, "integrate_s": result.wall_s}  # fmt: skip
    summary["wall"] = wall
    if args.out:
        bar.message("sim run: plots, GIF and report")
        summary["files"] = _write_outputs(result, scene, summary, Path(args.out))
    wall["outputs_s"] = time.perf_counter() - t_run
    summary["wall_s"] = time.perf_counter() - t0
    summary["wall_s_covers"] = "scene load and compile, kernel warm-up, run, outputs"
    if args.out:  # last, so that it holds the whole command's wall time
        (Path(args.out) / "summary.json").write_text(json.dumps(_plain(summary), indent=2))
    ok = result.error is None and summary["captured"] is not False
    if result.error is not None:
        summary["message"] = str(result.error)
    summary["ok"] = ok
    return summary


def _positive(text: str) -> float:
    """An argument that must be a number > 0 (argparse: exit 2 with the value otherwise)."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"{text!r}: must be a number > 0")
    return value


def _write_outputs(result: Any, scene: Any, summary: dict[str, Any], out: Path) -> list[str]:
    """Snapshots, tension and energy plots, the GIF and report.html into ``out``."""
    from sim.viz import plots
    from sim.viz.report import physics_report

    files = [*plots.snapshots(result, out, scene.output.snapshots)]
    files += plots.tension_energy(result, out)
    files.append(plots.animation(result, out, scene.output.gif_frames))
    files.append(physics_report(result, scene, summary, out / "report.html"))
    return [str(f) for f in [*files, out / "summary.json"]]


@contextlib.contextmanager
def _watching(state: Any, bar: Any, period_s: float = 0.2) -> Iterator[None]:
    """While the body runs, a thread reads ``state.t_s`` (simulated s, advanced by the
    run after each chunk of steps) every ``period_s`` wall s and updates ``bar``."""
    stop = threading.Event()

    def watch() -> None:
        while not stop.wait(period_s):
            bar.update(float(state.t_s))

    thread = threading.Thread(target=watch, name="sim-run-progress", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()
        bar.update(float(state.t_s))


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
    run.add_argument("--progress-every", type=_positive, default=10.0, metavar="S",
                     help="wall seconds between progress lines when stderr is not a "
                     "terminal (default 10)")  # fmt: skip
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
