"""The SITL load pin (``sim.sitl.payload.TetherEmulator`` over ``SitlPlant``): peak-hold
samples, so a 2 ms tensioning pulse between two 10 Hz samples is seen by the next one."""

from __future__ import annotations

import numpy as np
import pytest

from sim.physics.compile import compile_scene
from sim.scenes.loader import load_scene
from sim.sitl.payload import TetherEmulator
from sim.sitl.plant import COAST, PlantParams, SitlPlant


@pytest.fixture(scope="module")
def plant() -> SitlPlant:
    scene = load_scene("capture-spin", {"seed": 0})
    model, state = compile_scene(scene)
    return SitlPlant(model, state, PlantParams(), coast_s=2.0)


def _sample(pin: TetherEmulator) -> float:
    ((_, s),) = pin.handle("TETHER_REQ", {})
    return float(s["Tension"])


def test_a_pulse_between_samples_is_seen_by_the_next_one(plant: SitlPlant) -> None:
    """Coast (taut, unspun star: the quasi-static load of a massless taut tether is the
    module's thrust component along its arm, outward). A 2 ms pulse of all four nozzles
    (0.5 N) starts and ends between two samples — the plant holds only its frame mean
    (0.05 N over 20 ms) and the instantaneous load is 0 again at the sample — yet the
    next sample reads the pulse's full load 0.5 N · (x̂_B · ê_arm); the one after reads 0
    (the peak restarts at each sample)."""
    assert plant.phase == COAST
    k = 0
    view, pin = plant.view(k), TetherEmulator(plant.view(k))
    assert _sample(pin) == 0.0
    r, R_IB = plant.module_pose(k)
    x = plant.points_I()
    e = r - x[plant.model.arm_points(k)[-2]]
    expected = max(0.0, 0.5 * float(R_IB[:, 0] @ e) / float(np.linalg.norm(e)))
    assert expected > 0.05  # the thrust points away from the attachment (SPEC.md §2)
    view.apply_thrust(np.full(4, 0.125), 0.5 / (9.80665 * 0.6))  # the pulse opens
    view.apply_thrust(np.full(4, 0.05 / 4), 0.05 / (9.80665 * 0.6))  # its frame mean
    plant.step_frame(0.02)
    view.apply_thrust(np.zeros(4), 0.0)  # closed
    assert plant.attachment_tension_n(k) == 0.0
    assert _sample(pin) == pytest.approx(expected, rel=1e-9)
    assert _sample(pin) == 0.0
