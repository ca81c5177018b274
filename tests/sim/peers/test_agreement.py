"""MuJoCo agrees with our plant on taut arms, within the step's error — and a wrong peer
model does not."""

from __future__ import annotations

import pytest

pytest.importorskip("mujoco")


def test_taut_spinning_star_agrees_within_the_step_error() -> None:
    """Reference: MuJoCo 3+/4 (independent engine), same undamped tether as spatial
    tendons with a 0..l0 dead band, same semi-implicit Euler step. Every arm is taut the
    whole 0.25 s (spin 3 rad/s, pre-stretched); positions agree within the tolerance
    derived from our step's error (2 × Richardson estimate), which is itself small
    against the travel; with MuJoCo's tendons 1 % stiffer the check fails."""
    from sim.peers.compare import agreement

    res = agreement(horizon_s=0.25)
    assert res["taut_throughout"] and res["tension_min_n"] > 1.0
    assert res["agree"], res
    assert res["tolerance_m"] < 1e-3 * res["travel_m"]
    assert not res["mujoco_warnings"]
    wrong = agreement(horizon_s=0.25, stiffness_scale=1.01)
    assert not wrong["agree"], wrong
