"""The crawl planner (``fsw.apps.crawl_planner``) and the map claims on the crosslink."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fsw.apps.crawl_planner import CrawlPlanner, PlannerParams, cell_directions, cell_done_mask


def _stance_R_CT(n: np.ndarray, h: np.ndarray, tilt_rad: float) -> np.ndarray:
    """R_CT of a camera standing on a face with normal n, heading h (the plant's stance:
    ``sim.sitl.crawl.SurfaceWalker.body_pose``, written out here on its own)."""
    z = math.cos(tilt_rad) * h - math.sin(tilt_rad) * n
    x = np.cross(n, h)
    y = np.cross(z, x)
    return np.column_stack([x, y, z]).T


def test_a_cell_is_done_at_its_fraction_of_bins() -> None:
    p = PlannerParams()
    bins = np.zeros((24, 48), dtype=bool)
    assert cell_done_mask(bins, p) == 0
    bins[:] = True
    assert cell_done_mask(bins, p) == (1 << 48) - 1
    bins[:] = False
    bins[0:6, 0:4] = True  # cell 0 whole
    bins[6:12, 4:8] = True
    bins[6:7, 4:8] = False  # cell 13 (band 1, sector 1): 20 of 24 bins = 0.83
    bins[6:8, 8:12] = True  # cell 14: 8 of 24
    assert cell_done_mask(bins, p) == (1 << 0) | (1 << 13)
    with pytest.raises(ValueError, match="not a multiple"):
        cell_done_mask(np.zeros((10, 48), dtype=bool), p)


def test_cell_directions_are_unit_and_spread_over_the_sphere() -> None:
    d = cell_directions(PlannerParams())
    assert d.shape == (48, 3)
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)
    assert np.allclose(d.mean(axis=0), 0.0, atol=1e-12)  # balanced: equal solid angles


def test_the_nearest_free_cell_is_the_goal_and_claims_split_the_target() -> None:
    """Nearest not-done cell; one a lower-id live peer claims is not taken; a higher-id
    peer's claim on this module's goal does not take it away; a lost peer (no longer in
    the claims) leaves its cell free again."""
    here = np.array([0.31, 0.17, 0.9])  # no tie between cells
    dirs = cell_directions(PlannerParams())
    order = np.argsort(-(dirs @ here))
    p2 = CrawlPlanner(2)
    assert p2.choose_goal(here, 0, {}) == order[0]
    p2.goal = None
    assert p2.choose_goal(here, 0, {1: int(order[0])}) == order[1]  # module 1 has it
    assert p2.choose_goal(here, 0, {1: int(order[0]), 3: int(order[1])}) == order[1]
    p2.goal = None
    done = 1 << int(order[0])
    assert p2.choose_goal(here, done, {}) == order[1]
    assert p2.choose_goal(here, 0, {}) == order[1]  # kept while not done
    assert CrawlPlanner(1).choose_goal(here, (1 << 48) - 1, {}) is None


def test_a_goal_chased_too_long_is_given_up() -> None:
    p = CrawlPlanner(1, PlannerParams(max_goal_steps=3))
    here = np.array([1.0, 0.0, 0.0])
    g = p.choose_goal(here, 0, {})
    R = _stance_R_CT(np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), p.p.tilt_rad)
    for _ in range(3):
        p.step_towards(g, R)
    assert p.choose_goal(here, 0, {}) != g and g in p.given_up


@pytest.mark.parametrize(
    ("goal", "turn"),
    [([1.0, 0.0, 0.3], 0.0), ([0.0, 1.0, 0.3], math.pi / 2), ([0.0, -1.0, 0.3], -math.pi / 2),
     ([-1.0, 0.0, 0.3], math.pi)],
)  # fmt: skip
def test_the_step_turns_toward_the_goal_about_the_face_normal(
    goal: list[float], turn: float
) -> None:
    """On the +z face heading +x: a goal toward +y is a quarter turn left (right-handed
    about +z), toward −x a half turn; the step is ``step_m``."""
    p = CrawlPlanner(1)
    tilt = p.p.tilt_rad
    R = _stance_R_CT(np.array([0, 0, 1.0]), np.array([1.0, 0, 0]), tilt)
    k = 0
    p.dirs = np.array([np.asarray(goal) / np.linalg.norm(goal)])
    step = p.step_towards(k, R)
    assert abs(math.remainder(step.turn_rad - turn, 2 * math.pi)) < 1e-9
    assert step.length_m == p.p.step_m


def test_a_goal_under_the_module_spirals_out_and_one_behind_is_walked_to() -> None:
    p = CrawlPlanner(1)
    R = _stance_R_CT(np.array([0, 0, 1.0]), np.array([1.0, 0, 0]), p.p.tilt_rad)
    p.dirs = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    up = p.step_towards(0, R)
    assert up.turn_rad == pytest.approx(math.pi / 2) and up.length_m == 0.5 * p.p.step_m
    behind = p.step_towards(1, R)
    assert behind.turn_rad == 0.0 and behind.length_m == p.p.step_m
