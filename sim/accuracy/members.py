"""Ensemble members (SPEC.md §3.8): a physically dispersed start, run, per-member statistics.

Dispersion (uniform, independent, seeded by the member's seed): the star's initial
velocity ±1 mm/s per axis, each module's attitude ±0.1° about each body axis, the
target's angular velocity ±0.05°/s per axis. The round-off-floor members instead move
every tether node by ``offset_m`` (1e-12 m) along its own seeded direction.

Statistics per member (names in ``STAT_NAMES``; NaN = did not happen): latch time per
module (first sample with the module latched, samples every ``sample_s``), target faces
touched by the tether at the horizon, peak tether strain, peak penetration, peak segment
tension per arm (over the samples), each module's distance from the target centre at the
horizon, energy dissipated (E at ``start_s`` − E at the horizon, J); ``captured`` as
``bolas sim run`` defines it (``sim.physics.capture``), judged on the samples.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from sim.accuracy import plant
from sim.accuracy.ensemble_stats import Ensemble
from sim.physics import capture, run

VELOCITY_M_S = 1e-3
ATTITUDE_DEG = 0.1
TARGET_RATE_DEG_S = 0.05
FLOOR_OFFSET_M = 1e-12


@dataclass(frozen=True)
class EnsemblePlan:
    """What one ensemble runs: scene + overrides (integrator included), horizon, the
    statistics window start (s) and the sample interval (s)."""

    scene: str
    overrides: dict[str, Any]
    horizon_s: float
    start_s: float = 0.25
    sample_s: float = 5e-4


def stat_names(n_modules: int) -> tuple[str, ...]:
    mods = range(1, n_modules + 1)
    return (
        *(f"latch_time_s_m{b}" for b in mods),
        "faces_touched",
        "peak_strain",
        "peak_penetration_m",
        *(f"peak_tension_n_arm{b}" for b in mods),
        *(f"distance_m_m{b}" for b in mods),
        "energy_dissipated_j",
    )


def disperse(plan: EnsemblePlan, seed: int) -> tuple[dict[str, Any], np.ndarray]:
    """Scene overrides with the seeded velocity / target-rate dispersion, and the module
    attitude perturbations (M, 3) (rotation vectors, rad) to apply to the compiled state."""
    rng = np.random.default_rng(seed)
    base = plant.merge(
        _scene_defaults(plan.scene), plan.overrides
    )  # the dispersion adds to the scene's own values
    v0 = np.array(base["initial"]["velocity_I_m_s"], float)
    w0 = np.array(base["target"]["omega_T_deg_s"], float)
    dv = rng.uniform(-VELOCITY_M_S, VELOCITY_M_S, 3)
    dw = rng.uniform(-TARGET_RATE_DEG_S, TARGET_RATE_DEG_S, 3)
    over = plant.merge(
        plan.overrides,
        {
            "horizon_s": plan.horizon_s,
            "initial": {"velocity_I_m_s": list(v0 + dv)},
            "target": {"omega_T_deg_s": list(w0 + dw)},
        },
    )
    n_mod = int(base["tether"]["arms"])
    rot = np.radians(rng.uniform(-ATTITUDE_DEG, ATTITUDE_DEG, (n_mod, 3)))
    return over, rot


def _scene_defaults(scene: str) -> dict[str, Any]:
    from sim.scenes import load_scene

    return load_scene(scene).model_dump()


def rotate_modules(state: Any, rotvec_B: np.ndarray) -> None:
    """Turn each module by a small body-frame rotation, keeping its body rates."""
    for b, rv in enumerate(rotvec_B):
        r_old = Rotation.from_quat(state.q[b])
        r_new = r_old * Rotation.from_rotvec(rv)
        state.L[b] = r_new.apply(r_old.inv().apply(state.L[b]))
        state.q[b] = r_new.as_quat()


def offset_nodes(model: Any, state: Any, seed: int, offset_m: float) -> None:
    d = np.random.default_rng(seed).normal(size=(model.n_nodes, 3))
    state.x[: model.n_nodes] += offset_m * d / np.linalg.norm(d, axis=1, keepdims=True)


class _Samples:
    """What ``capture.evaluate`` reads from a run result: t, x, tr, tq."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.x: list[np.ndarray] = []
        self.tr: list[np.ndarray] = []
        self.tq: list[np.ndarray] = []

    def add(self, state: Any) -> None:
        self.t.append(state.t_s)
        self.x.append(state.x.copy())
        self.tr.append(state.tr.copy())
        self.tq.append(state.tq.copy())

    def arrays(self) -> SimpleNamespace:
        return SimpleNamespace(
            t=np.array(self.t), x=np.array(self.x), tr=np.array(self.tr), tq=np.array(self.tq)
        )


def run_member(plan: EnsemblePlan, seed: int, floor_seed: int | None = None) -> dict[str, Any]:
    """One member: dispersed by ``seed``; with ``floor_seed`` also every node moved by
    ``FLOOR_OFFSET_M`` (the round-off-floor twin). Returns statistics + captured + stop."""
    over, rot = disperse(plan, seed)
    model, state = plant.compile_run(plan.scene, over)
    rotate_modules(state, rot)
    if floor_seed is not None:
        offset_nodes(model, state, floor_seed, FLOOR_OFFSET_M)
    stats = run.new_stats(model)
    M = model.n_modules
    latch_t = np.full(M, np.nan)
    tension = np.zeros(M)
    samples = _Samples()
    stopped = None
    try:
        plant.advance(model, state, plan.start_s, stats)
        e_start = plant.total_energy_j(model, state)
        stats = run.new_stats(model)  # peaks over the window only
        n_samples = round((plan.horizon_s - plan.start_s) / plan.sample_s)
        for _ in range(n_samples):
            plant.advance(model, state, plan.sample_s, stats)
            samples.add(state)
            tension = np.maximum(tension, plant.arm_tension_max_n(model, state))
            newly = np.isnan(latch_t) & (state.latch[:, 0] > 0)
            latch_t[newly] = state.t_s
    except plant.GuardError as error:
        stopped = f"{error.cause} at {error.t_s:.4g} s"
        e_start = np.nan
    values = _statistics(model, state, samples, latch_t, stats, tension, e_start)
    res = samples.arrays()
    captured = bool(capture.evaluate(model, res)["captured"]) if len(res.t) else False
    return {"values": values, "captured": captured and stopped is None, "stopped": stopped}


def _statistics(
    model: Any,
    state: Any,
    samples: _Samples,
    latch_t: np.ndarray,
    stats: np.ndarray,
    tension: np.ndarray,
    e_start: float,
) -> np.ndarray:
    N = model.n_nodes
    faces = len(capture.faces_near(model, state.x[:N], state.tr, state.tq))
    dist = np.linalg.norm(state.x[N:] - state.tr, axis=1)
    e_end = plant.total_energy_j(model, state)
    return np.array(
        [
            *latch_t,
            float(faces),
            float(stats[0]),
            max(float(stats[2]), 0.0),
            *tension,
            *dist,
            e_start - e_end,
        ]
    )


def run_ensemble(plan: EnsemblePlan, seeds: list[int]) -> Ensemble:
    rows = [run_member(plan, s) for s in seeds]
    M = len(rows[0]["values"]) and int(_scene_defaults(plan.scene)["tether"]["arms"])
    return Ensemble(
        names=stat_names(M),
        values=np.array([r["values"] for r in rows]),
        captured=np.array([r["captured"] for r in rows]),
        seeds=tuple(seeds),
    )


def roundoff_floors(plan: EnsemblePlan, seeds: list[int]) -> dict[str, float]:
    """Per statistic: the largest |difference| between a member and its twin started with
    every node moved by 1e-12 m (NaN-vs-NaN counts 0, NaN-vs-value infinite)."""
    names = stat_names(int(_scene_defaults(plan.scene)["tether"]["arms"]))
    floors = np.zeros(len(names))
    for s in seeds:
        a = run_member(plan, s)["values"]
        b = run_member(plan, s, floor_seed=s + 1_000_003)["values"]
        d = np.where(np.isnan(a) & np.isnan(b), 0.0, np.abs(a - b))
        floors = np.maximum(floors, np.nan_to_num(d, nan=np.inf))
    return dict(zip(names, map(float, floors), strict=True))
