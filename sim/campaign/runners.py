"""Case runners: one function per way of flying a case, chosen by reference.

A **case runner** is a plain top-level function (so it pickles to worker processes and
Dask workers by reference)::

    runner(scene: dict, overrides: dict, seed: int) -> dict

``scene`` is the scene's raw TOML table, ``overrides`` nested tables merged over it (the
campaign's ``--set`` and the varied values), ``seed`` the case's own seed. It returns a
JSON-able dict with at least ``outcome`` (``captured`` is the only success), and may give
``captured`` (bool | None), ``cause`` (why not captured), ``message``, ``metrics`` (a flat
dict of numbers: compared bit for bit on re-runs) and ``timing`` (wall-clock figures: not
compared). It must be deterministic in ``(scene, overrides, seed)``.

Runners are named ``"module:function"`` (``--runner``); ``physics_case`` (the plant alone,
the ``bolas sim run`` path) is the default. A SITL runner (flight software in the loop)
plugs in the same way once ``sim.sitl`` offers one.

``execute_case`` wraps a runner for the executors: it adds the case's index, seed and
values, times it, and turns an exception into a recorded outcome (``invalid`` for a scene
that fails validation, ``exception`` for anything else) — only ``KeyboardInterrupt`` and
other non-``Exception`` errors escape.
"""

from __future__ import annotations

import hashlib
import importlib
import time
from collections.abc import Callable
from typing import Any

from sim.campaign.plan import merge

CaseRunner = Callable[[dict[str, Any], dict[str, Any], int], dict[str, Any]]

OUTCOMES = ("captured", "not_captured", "guard", "invalid", "exception")
_RESOLVED: dict[str, CaseRunner] = {}


def resolve_runner(ref: str) -> CaseRunner:
    """The function named ``"package.module:function"``. ``ValueError`` if it is not one."""
    if ref in _RESOLVED:
        return _RESOLVED[ref]
    module_name, sep, attr = ref.partition(":")
    if not sep or not module_name or not attr:
        raise ValueError(f"--runner {ref!r}: expected 'package.module:function'")
    try:
        module = importlib.import_module(module_name)
    except ImportError as error:
        raise ValueError(f"--runner {ref!r}: cannot import {module_name!r} ({error})") from None
    fn = getattr(module, attr, None)
    if not callable(fn):
        raise ValueError(f"--runner {ref!r}: {module_name} has no function {attr!r}")
    _RESOLVED[ref] = fn
    return fn


def _state_digest(state: Any) -> str:
    """SHA-256 of the final plant state's arrays (bit-level identity of a run)."""
    h = hashlib.sha256()
    for name in ("x", "v", "q", "L", "hw", "tr", "tv", "tq", "tL"):
        h.update(getattr(state, name).tobytes())
    h.update(repr(float(state.t_s)).encode())
    return h.hexdigest()


def physics_case(scene: dict[str, Any], overrides: dict[str, Any], seed: int) -> dict[str, Any]:
    """The plant alone, as ``bolas sim run``: validate, compile, simulate to the horizon
    (a guard stops the run and is the outcome), judge capture (``sim.physics.capture``).

    Outcomes: ``captured`` (no guard and captured), ``guard`` (cause: the guard's cause —
    nan, strain, penetration, energy), ``not_captured`` (cause ``no wrap`` when fewer than
    the needed faces are wrapped at the horizon, ``not held`` when a module left the hold
    distance after the wrap, ``no target`` for a scene without one)."""
    from sim.physics.compile import compile_scene
    from sim.physics.run import simulate
    from sim.scenes.schema import Scene

    sc = Scene.model_validate(merge(scene, {**overrides, "seed": seed}))
    model, state = compile_scene(sc)
    result = simulate(model, state, samples=sc.output.samples, raise_on_guard=False)
    s = result.summary
    cap = s.get("capture") or {}
    metrics: dict[str, Any] = {
        "sim_s": s["sim_s"],
        "steps": s["steps"],
        "dt_s": s["dt_s"],
        "max_penetration_m": s["max_penetration_m"],
        "max_strain": s["max_strain"],
        "max_tension_n": s["max_tension_n"],
        "energy_final_j": s["energy"]["final_j"],
        "energy_max_rel_growth": s["energy"]["max_rel_growth"],
        "faces_wrapped_final": cap.get("faces_wrapped_final"),
        "faces_wrapped_max": cap.get("faces_wrapped_max"),
        "wrap_first_s": cap.get("wrap_first_s"),
        "max_module_distance_after_wrap_m": cap.get("max_module_distance_after_wrap_m"),
        "state_sha256": _state_digest(result.state),
    }
    captured = s["captured"]
    cause: str | None = None
    message: str | None = None
    if result.error is not None:
        outcome, cause, message = "guard", result.error.cause, str(result.error)
        metrics["guard_t_s"] = result.error.t_s
    elif captured:
        outcome = "captured"
    else:
        outcome = "not_captured"
        if captured is None:
            cause = "no target"
        elif (cap.get("faces_wrapped_final") or 0) < cap.get("wrap_faces_needed", 0):
            cause = "no wrap"
        else:
            cause = "not held"
    return {
        "outcome": outcome,
        "captured": captured,
        "cause": cause,
        "message": message,
        "metrics": metrics,
        "timing": {"sim_wall_s": result.wall_s, "us_per_step": s["us_per_step"]},
    }


def execute_case(
    runner_ref: str,
    scene: dict[str, Any],
    index: int,
    seed: int,
    params: dict[str, Any],
    overrides: dict[str, Any],
) -> dict[str, Any]:
    """Run one case and return its record (see the module docstring)."""
    from pydantic import ValidationError

    t0 = time.perf_counter()
    try:
        out = dict(resolve_runner(runner_ref)(scene, overrides, seed))
    except ValidationError as error:
        out = {"outcome": "invalid", "cause": "scene validation", "message": str(error)}
    except Exception as error:  # a bug or an unforeseen state: recorded, not fatal
        out = {
            "outcome": "exception",
            "cause": type(error).__name__,
            "message": f"{type(error).__name__}: {error}",
        }
    outcome = out.get("outcome")
    if outcome not in OUTCOMES:
        out = {
            "outcome": "exception",
            "cause": "bad runner result",
            "message": f"runner {runner_ref} returned outcome {outcome!r}; expected {OUTCOMES}",
        }
    timing = dict(out.pop("timing", None) or {})
    timing["case_wall_s"] = time.perf_counter() - t0
    return {
        "index": index,
        "seed": seed,
        "params": params,
        "outcome": out["outcome"],
        "captured": out.get("captured"),
        "cause": out.get("cause"),
        "message": out.get("message"),
        "metrics": out.get("metrics") or {},
        "timing": timing,
    }


#: Record fields that must reproduce bit for bit (everything but ``timing``).
REPRODUCIBLE = ("index", "seed", "params", "outcome", "captured", "cause", "message", "metrics")


def reproducible(record: dict[str, Any]) -> dict[str, Any]:
    return {k: record.get(k) for k in REPRODUCIBLE}
