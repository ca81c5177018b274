"""Old tree vs new tree, side by side in one run: µs per step of the plant kernels, the
``bolas bench peers`` figures, and the numba cold compile (CPU seconds).

    .venv/bin/python benchmarks/physics_oldnew.py OLD_TREE NEW_TREE [--repeats 3] [--cold]
        [--peers-steps 5000] [--out FILE.json]

Each measurement runs in a fresh subprocess with ``PYTHONPATH`` at the tree, the two trees
alternating (old, new, old, new, …) so that a change of machine load hits both; the
ratio new / old of each figure is the median over the repeats. ``--cold`` first deletes
each tree's numba cache of ``sim/physics`` and measures the CPU time (user + system) of
the first call of every integrator (the compile). Results: benchmarks/physics.md.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Any

# "scene/method": (steps to skip first, steps timed, scene overrides); capture-spin's
# window is the impact (0.08 s on); RK4 there with friction off (explicit friction's
# step limit is ~2e-12 s)
CASES = {
    "tether-snap/symplectic_euler": (2000, 6000, {}),
    "tether-snap/implicit_euler": (2000, 6000, {}),
    "tether-snap/rk4": (2000, 6000, {}),
    "capture-spin/symplectic_euler": (16000, 3000, {}),
    "capture-spin/implicit_euler": (16000, 3000, {}),
    "capture-spin/rk4": (16000, 3000, {"forces": {"friction": False}}),
}

STEP_SNIPPET = """
import json, sys, time
from sim.physics import run
from sim.physics.compile import compile_scene
from sim.scenes import load_scene
out = {}
for case, (skip, n, extra) in json.loads(sys.argv[1]).items():
    scene, method = case.split("/")
    m, s = compile_scene(load_scene(scene, {**extra, "integrator": {"method": method}}))
    run.warm_up(m, s)
    run.step(m, s, skip)
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        run.step(m, s, n // 3)
        best = min(best, (time.perf_counter() - t0) / (n // 3))
    out[case] = 1e6 * best
print(json.dumps(out))
"""

COLD_SNIPPET = """
import json, resource, time
from sim.physics import run
from sim.physics.compile import compile_scene
from sim.scenes import load_scene
r0 = resource.getrusage(resource.RUSAGE_SELF)
t0 = time.perf_counter()
for method in ("symplectic_euler", "implicit_euler", "rk4"):
    over = {"integrator": {"method": method}, "forces": {"friction": method != "rk4"}}
    m, s = compile_scene(load_scene("capture-spin", over))
    run.warm_up(m, s)
r1 = resource.getrusage(resource.RUSAGE_SELF)
cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
print(json.dumps({"cold_compile_cpu_s": cpu, "cold_compile_wall_s": time.perf_counter() - t0}))
"""


def _py(tree: Path, code: str, *args: str) -> dict[str, Any]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    res = subprocess.run(
        [sys.executable, "-c", code, *args], cwd=tree, env=env, capture_output=True, text=True
    )
    if res.returncode != 0:
        raise RuntimeError(f"{tree}: {res.stderr[-2000:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def _peers(tree: Path, steps: int) -> dict[str, Any]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    bolas = Path(sys.executable).with_name("bolas")
    res = subprocess.run(
        [str(bolas), "bench", "peers", "--json", "--steps", str(steps)],
        cwd=tree, env=env, capture_output=True, text=True,
    )  # fmt: skip
    if res.returncode != 0:
        raise RuntimeError(f"{tree}: {res.stderr[-2000:]}")
    return json.loads(res.stdout)


def _drop_cache(tree: Path) -> None:
    for f in (tree / "sim" / "physics").rglob("__pycache__/*.nb[ic]"):
        f.unlink()


def _flat(d: Any, prefix: str = "") -> dict[str, float]:
    """Every µs-per-step figure of a peers result, by path."""
    out: dict[str, float] = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(_flat(v, f"{prefix}{k}/"))
    elif isinstance(d, int | float) and "us" in prefix:
        out[prefix.rstrip("/")] = float(d)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("old", type=Path)
    ap.add_argument("new", type=Path)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cold", action="store_true")
    ap.add_argument("--peers-steps", type=int, default=5000, help="0: skip bolas bench peers")
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args()
    trees = {"old": a.old.resolve(), "new": a.new.resolve()}
    runs: dict[str, list[dict[str, float]]] = {"old": [], "new": []}
    result: dict[str, Any] = {"trees": {k: str(v) for k, v in trees.items()}}
    if a.cold:
        result["cold"] = {}
        for name, tree in trees.items():
            _drop_cache(tree)
            result["cold"][name] = _py(tree, COLD_SNIPPET)
    for _ in range(a.repeats):
        for name, tree in trees.items():
            fig = _py(tree, STEP_SNIPPET, json.dumps(CASES))
            if a.peers_steps > 0:
                peers = _flat(_peers(tree, a.peers_steps))
                fig.update({f"peers/{k}": v for k, v in peers.items()})
            runs[name].append(fig)
    keys = sorted(set(runs["old"][0]) & set(runs["new"][0]))
    result["median"] = {
        k: {n: statistics.median(r[k] for r in runs[n]) for n in runs} for k in keys
    }
    result["ratio_new_over_old"] = {
        k: statistics.median(n[k] / o[k] for o, n in zip(runs["old"], runs["new"], strict=True))
        for k in keys
    }
    result["runs"] = runs
    text = json.dumps(result, indent=2)
    if a.out:
        a.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
