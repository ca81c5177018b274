"""Conservation check (SPEC.md §3.8, 3): every dissipation off, energy and momentum.

``ELASTIC`` turns off tether damping, contact damping (nodes and modules), friction,
grippers and drag; what is left (tether elasticity, Hertz contact, rigid bodies, a
dynamic target) is conservative, so a symplectic integrator keeps the total energy
within a bounded oscillation and linear and angular momentum to round-off.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sim.accuracy import plant
from sim.physics import run

ELASTIC: dict[str, Any] = {
    "tether": {"damping_ratio": 0.0},
    "forces": {"tether_damping": False, "friction": False, "grippers": False, "drag": False},
    "contact": {"node_damping_n_s_m": 0.0, "module_damping_n_s_m": 0.0},
    "integrator": {"guard_energy_growth": 10.0},
}


def drift(
    scene: str, overrides: dict[str, Any], horizon_s: float, sample_s: float = 1e-3
) -> dict[str, Any]:
    """Largest |E − E0| / E0 over samples every ``sample_s`` to ``horizon_s``, the final
    one, and the final linear / angular momentum change relative to their scale
    (|p0| + Σ m|v|, the same for L). ``overrides`` go on top of ``ELASTIC``."""
    model, state = plant.compile_run(
        scene, plant.merge(plant.merge(ELASTIC, overrides), {"horizon_s": horizon_s})
    )
    e0 = plant.total_energy_j(model, state)
    p0, h0 = run.momentum(model, state)
    p_scale = float(np.sum(model.mass * np.linalg.norm(state.v, axis=1))) + 1e-300
    h_scale = (
        float(np.sum(model.mass * np.linalg.norm(np.cross(state.x, state.v), axis=1)))
        + float(np.abs(state.L).sum())
        + float(np.abs(state.tL).sum())
        + 1e-300
    )
    stats = run.new_stats(model)
    worst, t_worst = 0.0, 0.0
    for _ in range(round(horizon_s / sample_s)):
        plant.advance(model, state, sample_s, stats)
        rel = abs(plant.total_energy_j(model, state) - e0) / abs(e0)
        if rel > worst:
            worst, t_worst = rel, state.t_s
    p, h = run.momentum(model, state)
    return {
        "energy_max_rel": worst,
        "energy_max_at_s": t_worst,
        "energy_final_rel": (plant.total_energy_j(model, state) - e0) / abs(e0),
        "momentum_rel": float(np.abs(p - p0).max() / p_scale),
        "angular_momentum_rel": float(np.abs(h - h0).max() / h_scale),
        "integrator": model.report.method_name,
        "dt_s": model.dt_s,
        "horizon_s": horizon_s,
    }
