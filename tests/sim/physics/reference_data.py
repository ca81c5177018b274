"""Recorded behaviour of the plant kernels, to hold refactors of ``sim.physics`` to it.

``PYTHONPATH=TREE python tests/sim/physics/reference_data.py [OUT.npz [SCENE ...]]``
re-records ``data/plant_reference.npz`` from the tree TREE: for each of capture-still,
capture-spin, tether-snap and tether-free and each integrator, every point position
(nodes, then modules) at ``TIMES_S`` and the step at which each module latched (-1: not
latched by the last time). Re-recorded (one process) at the change to the contact depth
inside the target (entry-side faces, ``sim.physics.kernels.contact_depth``), which moved
every target scene (and, at the rounding level, the implicit-Euler tether scenes, whose
fast-math kernels are compiled with the contact code inlined); first recorded at
d4278e1, before the Model/Data split, which it held to 1e-12 m. Re-record only when the
physics is meant to change, and in a fresh process (``test_reference`` says why). Every
case runs at the scene's own step (no substeps).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

from sim.physics import run
from sim.physics.compile import compile_scene
from sim.scenes import load_scene

DATA = Path(__file__).parent / "data" / "plant_reference.npz"
SCENES = ("capture-still", "capture-spin", "tether-snap", "tether-free")
METHODS = ("symplectic_euler", "implicit_euler", "rk4")
TIMES_S = (0.05, 0.1, 0.15, 0.2, 0.25)
CHUNK = 500
# RK4 treats contact friction explicitly: its step limit with friction is ~2e-12 s (1e11
# steps to 0.25 s), so on the scenes with a target it is recorded with friction off
RK4_ON_TARGET = {"forces": {"friction": False}}
TARGET_SCENES = ("capture-still", "capture-spin")


def _copy(state: Any) -> Any:
    """A full copy of the plant state (every array, the contact cache included)."""
    c = state.copy()
    for name, val in vars_of(state).items():
        if isinstance(val, np.ndarray):
            setattr(c, name, val.copy())
    return c


def vars_of(state: Any) -> dict[str, Any]:
    slots = getattr(type(state), "__slots__", ())
    return {n: getattr(state, n) for n in slots if not n.startswith("_")}


def _latched(state: Any) -> np.ndarray:
    return state.latch[:, 0] > 0.5


def record_case(
    scene: str, method: str, extra: dict[str, Any] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(positions (T, P, 3) at ``TIMES_S``, latch step per module (M,)); ``extra``:
    further scene overrides."""
    horizon = max(TIMES_S)
    over: dict[str, Any] = {"horizon_s": horizon, "integrator": {"method": method}}
    if method == "rk4" and scene in TARGET_SCENES:
        over.update(RK4_ON_TARGET)
    over.update(extra or {})
    model, state = compile_scene(load_scene(scene, over))
    targets = [round(t / model.dt_s) for t in TIMES_S]
    latch_step = np.full(model.n_modules, -1, dtype=np.int64)
    out = np.zeros((len(TIMES_S), model.n_points, 3))
    done = 0
    for j, goal in enumerate(targets):
        while done < goal:
            n = min(CHUNK, goal - done)
            before = _copy(state)
            was = _latched(state)
            run.step(model, state, n)
            if np.any(_latched(state) & ~was):
                state = before  # redo the chunk a step at a time to time the latch
                for s in range(n):
                    prev = _latched(state)
                    run.step(model, state, 1)
                    latch_step[_latched(state) & ~prev] = done + s + 1
            done += n
        out[j] = state.x
    return out, latch_step


def record_all(scenes: tuple[str, ...] = SCENES) -> dict[str, np.ndarray]:
    data: dict[str, np.ndarray] = {"times_s": np.array(TIMES_S)}
    for scene in scenes:
        for method in METHODS:
            x, latch = record_case(scene, method)
            data[f"{scene}/{method}/x"] = x
            data[f"{scene}/{method}/latch_step"] = latch
            print(scene, method, "latch steps", latch.tolist(), flush=True)
    return data


if __name__ == "__main__":
    # python tests/sim/physics/reference_data.py [OUT.npz [SCENE ...]]
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else DATA
    np.savez_compressed(path, **record_all(tuple(sys.argv[2:]) or SCENES))
    print("wrote", path)
