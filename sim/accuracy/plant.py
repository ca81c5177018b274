"""The plant as the accuracy measurements use it: only ``bolas sim run``'s entry points.

Everything here goes through ``sim.scenes.load_scene``, ``sim.physics.compile.compile_scene``
and ``sim.physics.run`` (``step``, ``energy``, ``tensions``, ``new_stats``, ``warm_up``), so a
refactor of the kernels behind them changes nothing here. The state's fields read are the
ones ``bolas sim run`` reports: positions ``x`` (P, 3) (nodes first, then modules), module
attitude ``q`` (M, 4, scalar last), module angular momentum ``L`` (M, 3, I), latch flags
``latch[:, 0]``, target pose ``tr``/``tq``, the time ``t_s``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sim.physics import run
from sim.physics.compile import compile_scene
from sim.scenes import load_scene

GuardError = run.PhysicsGuardError


def compile_run(scene: str, overrides: dict[str, Any]) -> tuple[Any, Any]:
    """(model, state) of a built-in scene (or TOML path) with JSON-style overrides."""
    return compile_scene(load_scene(scene, overrides))


def merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    """Nested dict merge (``extra`` wins), new dict."""
    out = dict(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def advance(model: Any, state: Any, seconds: float, stats: np.ndarray) -> None:
    """Advance ``state`` by ``seconds`` (rounded to whole steps); raises ``GuardError``."""
    n = round(seconds / model.dt_s)
    if n > 0:
        run.step(model, state, n, stats)


def arm_tension_max_n(model: Any, state: Any) -> np.ndarray:
    """Largest segment tension (N) of each arm at ``state`` (arms,)."""
    t = run.tensions(model, state)
    arms = model.n_modules
    return np.array([t[model.arm_points(a)[1:]].max() for a in range(arms)])


def total_energy_j(model: Any, state: Any) -> float:
    return float(run.energy(model, state).sum())
