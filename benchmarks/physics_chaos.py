"""Is capture-spin's step sensitivity chaos? Perturb the initial state by ε and compare.

Runs capture-spin (symplectic Euler IMEX) at a fixed step twice — unperturbed and with
every tether node's initial position moved by ε (m) along a fixed random unit direction —
and reports the maximum module-position difference at several times; then the same
with the step halved (unperturbed), for the discretisation difference at equal times.

    .venv/bin/python benchmarks/physics_chaos.py [dt_s] [eps_m] [horizon_s]
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from sim.physics import run
from sim.physics.compile import compile_scene
from sim.scenes import load_scene


def trajectory(
    dt: float, eps: float, horizon: float, times: list[float]
) -> dict[float, np.ndarray]:
    """Module positions (M, 3) at each of ``times`` (s)."""
    model, state = compile_scene(
        load_scene(
            "capture-spin",
            {"horizon_s": horizon, "integrator": {"method": "symplectic_euler", "dt_s": dt}},
        )
    )
    if eps:
        d = np.random.default_rng(7).normal(size=3)
        state.x[: model.n_nodes] += eps * d / np.linalg.norm(d)
    out = {}
    done = 0
    for t in times:
        n = round(t / dt) - done
        run.step(model, state, n)
        done += n
        out[t] = state.x[model.n_nodes :].copy()
    return out


def main() -> None:
    dt = float(sys.argv[1]) if len(sys.argv) > 1 else 2e-6
    eps = float(sys.argv[2]) if len(sys.argv) > 2 else 1e-9
    horizon = float(sys.argv[3]) if len(sys.argv) > 3 else 3.0
    times = [t for t in (0.1, 0.25, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0) if t <= horizon]
    t0 = time.perf_counter()
    a = trajectory(dt, 0.0, horizon, times)
    b = trajectory(dt, eps, horizon, times)
    c = trajectory(dt / 2, 0.0, horizon, times)
    rows = [
        {
            "t_s": t,
            "perturbed_vs_unperturbed_m": float(np.abs(b[t] - a[t]).max()),
            "half_step_vs_step_m": float(np.abs(c[t] - a[t]).max()),
        }
        for t in times
    ]
    print(
        json.dumps(
            {"dt_s": dt, "eps_m": eps, "rows": rows, "wall_s": time.perf_counter() - t0},
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
