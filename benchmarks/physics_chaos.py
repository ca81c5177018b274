"""Is capture-spin's step sensitivity chaos? Three experiments (see physics_chaos.md).

``perturb``: capture-spin (symplectic Euler IMEX) at a fixed step twice — unperturbed and
with every tether node's initial position moved by ε (m) along one fixed random unit
direction — and the largest module-position difference at several times; then the same
with the step halved (unperturbed), for the discretisation difference at equal times.

``converge``: the same scene at halving steps, successive pairs compared at early times
(before, at and after the first impact), optionally with a force model switched off:
a consistent integrator's differences halve with the step (first order).

``variants``: ``perturb`` at one step for the scene as specified and with friction off,
the Stribeck peak off (μs = μd) and the grippers off.

    .venv/bin/python benchmarks/physics_chaos.py perturb [--dt 2e-6] [--eps 1e-9] [--horizon 3]
    .venv/bin/python benchmarks/physics_chaos.py converge [--set '{"forces": {"friction": false}}']
    .venv/bin/python benchmarks/physics_chaos.py variants [--eps 1e-9] [--horizon 0.6]
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from typing import Any

import numpy as np

from sim.physics import run
from sim.physics.compile import compile_scene
from sim.scenes import load_scene
from sim.scenes.overrides import parse_overrides

VARIANTS: dict[str, str] = {
    "as_specified": "",
    "no_friction": '{"forces": {"friction": false}}',
    "no_stribeck_peak": '{"contact": {"mu_static": 0.5}}',
    "no_grippers": '{"forces": {"grippers": false}}',
}


def trajectory(
    dt: float, eps: float, horizon: float, times: list[float], sets: str = ""
) -> dict[float, dict[str, Any]]:
    """Module (M, 3) and node (N, 3) positions and the latched flags at each of ``times`` (s)."""
    overrides: dict[str, Any] = parse_overrides(sets)
    overrides.update(horizon_s=horizon)
    overrides.setdefault("integrator", {}).update(method="symplectic_euler", dt_s=dt)
    model, state = compile_scene(load_scene("capture-spin", overrides))
    if eps:
        d = np.random.default_rng(7).normal(size=3)
        state.x[: model.n_nodes] += eps * d / np.linalg.norm(d)
    out = {}
    done = 0
    for t in times:
        n = round(t / dt) - done
        run.step(model, state, n)
        done += n
        out[t] = {
            "modules": state.x[model.n_nodes :].copy(),
            "nodes": state.x[: model.n_nodes].copy(),
            "latched": state.latch[:, 0].copy(),
        }
    return out


def _diff(a: dict[str, Any], b: dict[str, Any], key: str) -> float:
    return float(np.abs(a[key] - b[key]).max())


def perturb(dt: float, eps: float, horizon: float, sets: str = "") -> dict:
    times = [t for t in (0.1, 0.25, 0.3, 0.35, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0) if t <= horizon]
    a = trajectory(dt, 0.0, horizon, times, sets)
    b = trajectory(dt, eps, horizon, times, sets)
    c = trajectory(dt / 2, 0.0, horizon, times, sets)
    return {
        "dt_s": dt,
        "eps_m": eps,
        "set": sets,
        "rows": [
            {
                "t_s": t,
                "perturbed_vs_unperturbed_m": _diff(b[t], a[t], "modules"),
                "perturbed_vs_unperturbed_nodes_m": _diff(b[t], a[t], "nodes"),
                "half_step_vs_step_m": _diff(c[t], a[t], "modules"),
                "latched": int(a[t]["latched"].sum()),
            }
            for t in times
        ],
    }


def converge(sets: str) -> dict:
    times = [0.06, 0.07, 0.08, 0.1]
    dts = [4e-6, 2e-6, 1e-6, 5e-7, 2.5e-7]
    runs = {dt: trajectory(dt, 0.0, times[-1], times, sets) for dt in dts}
    return {
        "set": sets,
        "pairs": [
            {
                "dt_s": [a, b],
                "modules_m": {f"{t:g}": _diff(runs[a][t], runs[b][t], "modules") for t in times},
                "nodes_m": {f"{t:g}": _diff(runs[a][t], runs[b][t], "nodes") for t in times},
            }
            for a, b in itertools.pairwise(dts)
        ],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mode", choices=["perturb", "converge", "variants"])
    parser.add_argument("--dt", type=float, default=2e-6)
    parser.add_argument("--eps", type=float, default=1e-9)
    parser.add_argument("--horizon", type=float, default=None)
    parser.add_argument("--set", default="", help="scene overrides, JSON: '{\"forces\": {...}}'")
    args = parser.parse_args()
    t0 = time.perf_counter()
    if args.mode == "perturb":
        result: Any = perturb(args.dt, args.eps, args.horizon or 3.0, args.set)
    elif args.mode == "converge":
        result = converge(args.set)
    else:
        result = {
            name: perturb(args.dt, args.eps, args.horizon or 0.6, sets)
            for name, sets in VARIANTS.items()
        }
    print(json.dumps({"result": result, "wall_s": time.perf_counter() - t0}, indent=1))


if __name__ == "__main__":
    main()
