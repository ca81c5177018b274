"""Shared pieces of the campaign tests: a tiny, cheap scene variant and test runners."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from sim.campaign.runners import physics_case

#: capture-still cut down to ~20 ms a case: 4 nodes per arm, 0.2 s, a coarse step
#: (substepped if above the stability limit), 8 samples. Slow approaches do not reach
#: the target in 0.2 s ("no wrap"), fast ones wrap it: the campaign has both outcomes.
TINY: dict[str, Any] = {
    "horizon_s": 0.2,
    "tether": {"nodes_per_arm": 4},
    "integrator": {"method": "symplectic_euler", "dt_s": 5.0e-5, "substep": True},
    "output": {"samples": 8},
}
SCENE = "capture-still"
VARY = ["target.spin_deg_s=uniform(0,10)", "approach.speed_m_s=uniform(2,20)"]

INTERRUPT_AT = "BOLAS_TEST_INTERRUPT_AT"  # "seed:marker-path": raise at that case, once
RUN_LOG = "BOLAS_TEST_RUN_LOG"  # file that gets one line per finished case


def logging_case(scene: dict[str, Any], overrides: dict[str, Any], seed: int) -> dict[str, Any]:
    """``physics_case`` that (for the resume test) raises ``KeyboardInterrupt`` at the
    case with the given seed while the marker file exists (it deletes the marker), and
    logs the seed of every case it finishes."""
    spec = os.environ.get(INTERRUPT_AT)
    if spec:
        seed_text, marker = spec.split(":", 1)
        if seed == int(seed_text) and Path(marker).exists():
            Path(marker).unlink()
            raise KeyboardInterrupt("test interrupt")
    result = physics_case(scene, overrides, seed)
    log = os.environ.get(RUN_LOG)
    if log:
        with open(log, "a") as f:
            f.write(f"{seed}\n")
    return result
