"""Crawling on the target (``sim.sitl.crawl``): steps stay on the surface, cross edges as
the unfolded straight line does, and a re-seat is an internal motion of the assembly."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from sim.sitl.crawl import Crawler, CrawlParams, Stance, SurfaceWalker
from sim.sitl.rigid import Body, RigidAssembly

A = 0.575  # half edge of the reference cube, m
CUBE = np.array([[x, y, z] for x in (-A, A) for y in (-A, A) for z in (-A, A)])


def _face(w: SurfaceWalker, n: list[float]) -> int:
    return int(np.argmax(w.normals @ np.asarray(n, dtype=float)))


def _on_surface(w: SurfaceWalker, s: Stance) -> float:
    """Largest violation (m) of: on the stance's face plane, inside every other plane."""
    g = w.normals @ s.s_T + w.offsets
    return max(abs(g[s.face]), float(np.max(np.delete(g, s.face))), 0.0)


def test_a_belt_round_the_cube_closes_after_four_edges() -> None:
    """Closed form: from the top face's centre heading +x, a walk of 4 edges (4 × 1.15 m)
    crosses 4 edges, comes back to the start with the start heading."""
    w = SurfaceWalker(CUBE, CrawlParams(max_step_m=10.0))
    start = Stance(_face(w, [0, 0, 1]), np.array([0.0, 0.0, A]), np.array([1.0, 0.0, 0.0]))
    end, crossed = w.step(start, 0.0, 8 * A)
    assert crossed == 4 and end.face == start.face
    assert np.allclose(end.s_T, start.s_T, atol=1e-12)
    assert np.allclose(end.h_T, start.h_T, atol=1e-12)


def test_an_edge_crossing_continues_the_unfolded_line() -> None:
    """From (0.2, 0, A) on the top heading 30° off +x toward +y, 1 m of walk: the edge at
    x = A is met after (A − 0.2)/cos 30°, the rest runs down the +x face with the same
    angle to the edge (the unfolded straight line)."""
    w = SurfaceWalker(CUBE, CrawlParams(max_step_m=10.0))
    th = math.radians(30.0)
    start = Stance(_face(w, [0, 0, 1]), np.array([0.2, 0.0, A]),
                   np.array([math.cos(th), math.sin(th), 0.0]))  # fmt: skip
    end, crossed = w.step(start, 0.0, 1.0)
    a = (A - 0.2) / math.cos(th)
    rest = 1.0 - a
    expect = np.array([A, a * math.sin(th) + rest * math.sin(th), A - rest * math.cos(th)])
    assert crossed == 1 and end.face == _face(w, [1, 0, 0])
    assert np.allclose(end.s_T, expect, atol=1e-12)
    assert np.allclose(end.h_T, [0.0, math.sin(th), -math.cos(th)], atol=1e-12)


def test_a_turn_is_about_the_face_normal() -> None:
    w = SurfaceWalker(CUBE)
    start = Stance(_face(w, [0, 0, 1]), np.array([0.0, 0.0, A]), np.array([1.0, 0.0, 0.0]))
    end, crossed = w.step(start, math.pi / 2.0, 0.1)
    assert crossed == 0
    assert np.allclose(end.h_T, [0.0, 1.0, 0.0], atol=1e-12)
    assert np.allclose(end.s_T, [0.0, 0.1, A], atol=1e-12)


def test_a_step_is_clipped_to_the_longest_step() -> None:
    w = SurfaceWalker(CUBE, CrawlParams(max_step_m=0.15))
    start = Stance(_face(w, [0, 0, 1]), np.array([0.0, 0.0, A]), np.array([1.0, 0.0, 0.0]))
    end, _ = w.step(start, 0.0, 5.0)
    assert np.allclose(end.s_T, [0.15, 0.0, A])


def _polyhedron(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(24, 3)) * np.array([1.0, 0.6, 0.8])
    return p[ConvexHull(p).vertices]


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 50),
    moves=st.lists(
        st.tuples(st.floats(-math.pi, math.pi), st.floats(0.0, 3.0)), min_size=1, max_size=12
    ),
)
def test_any_walk_on_any_convex_polyhedron_stays_on_the_surface(
    seed: int, moves: list[tuple[float, float]]
) -> None:
    """Property: whatever the turns and lengths, every stance lies on its face (1e-9 m),
    its heading is a unit vector in the face's plane, and the body stands ``standoff_m``
    off the grip point along the normal with the camera ``tilt_deg`` below the plane."""
    p = CrawlParams(max_step_m=3.0)
    w = SurfaceWalker(_polyhedron(seed), p)
    s = w.nearest_stance(np.array([0.0, 0.0, 5.0]), np.array([1.0, 0.3, 0.0]))
    for turn, length in moves:
        s, _ = w.step(s, turn, length)
        n = w.normals[s.face]
        assert _on_surface(w, s) < 1e-9
        assert abs(np.linalg.norm(s.h_T) - 1.0) < 1e-12 and abs(n @ s.h_T) < 1e-9
        c, R = w.body_pose(s)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.linalg.det(R) > 0.0
        assert np.allclose(c - s.s_T, p.standoff_m * n, atol=1e-12)
        assert math.degrees(math.asin(-(R[:, 2] @ n))) == pytest.approx(p.tilt_deg)


def _assembly() -> RigidAssembly:
    target = Body(300.0, np.array([66.0, 66.0, 66.0]), np.zeros(3), np.array([0, 0, 0, 1.0]))
    mods = [Body(1.3, np.full(3, 0.002), np.array([0.0, 0.0, A + 0.05]),
                 np.array([0, 0, 0, 1.0])) for _ in range(3)]  # fmt: skip
    q, v = np.array([0, 0, 0, 1.0]), np.array([0.1, 0.0, 0.0])
    rg = RigidAssembly(target, mods, np.zeros((0, 4)), q, np.zeros(3), v, np.zeros(3),
                       np.zeros((3, 3)))  # fmt: skip
    rg.H = rg.J_T @ np.radians([1.0, 0.5, 0.2])
    return rg


def test_a_reseat_keeps_momentum_and_the_centre_of_mass() -> None:
    """An internal motion: H, X and V unchanged; the composite centre and inertia follow
    the module (so the target's place about X and the body rate change)."""
    rg = _assembly()
    H, X, V, c0 = rg.H.copy(), rg.X.copy(), rg.V.copy(), rg.c_T.copy()
    tr0, w0 = rg.target_r_I(), rg.w_T()
    walker = SurfaceWalker(CUBE)
    crawler = Crawler(walker, rg)
    assert crawler.start(0, 0.0, 0.0, 0.15)
    assert not crawler.start(0, 0.1, 0.0, 0.15)  # one step at a time
    assert crawler.advance(1.0) == [] and crawler.stepping(0)
    assert crawler.advance(4.0) == [0] and not crawler.stepping(0)
    assert np.array_equal(rg.H, H) and np.array_equal(rg.X, X) and np.array_equal(rg.V, V)
    moved = rg.modules[0].p_T
    assert np.allclose(rg.c_T - c0, 1.3 * (moved - [0.0, 0.0, A + 0.05]) / rg.mass)
    assert not np.allclose(rg.target_r_I(), tr0) and not np.allclose(rg.w_T(), w0)
    assert crawler.steps[0] == 1 and crawler.energy_j[0] == CrawlParams().grip_energy_j


def test_a_step_refuses_non_finite_input() -> None:
    crawler = Crawler(SurfaceWalker(CUBE), _assembly())
    assert not crawler.start(1, 0.0, math.nan, 0.1)
    assert not crawler.start(1, 0.0, 0.0, math.inf)
    assert crawler.energy_j[1] == 0.0


def test_the_first_stance_is_the_one_under_the_latched_pose() -> None:
    rg = _assembly()
    R = Rotation.from_euler("x", 30, degrees=True).as_matrix()
    rg.move_module(2, np.array([0.1, 0.2, A + 0.05]), R)
    s = Crawler(SurfaceWalker(CUBE), rg).stance(2)
    assert np.allclose(s.s_T, [0.1, 0.2, A]) and abs(s.h_T[2]) < 1e-12


def _latched_run(max_s: float, **params: bool) -> tuple[Any, dict[str, Any]]:
    from sim.sitl.config import SitlConfig
    from sim.sitl.runner import SitlRun

    flight = {f"crawl.{k}": v for k, v in params.items()}
    cfg = SitlConfig(start="latched", max_s=max_s, mapping_s=max_s, plots=False,
                     required_coverage=0.0, flight_params=flight)  # fmt: skip
    run = SitlRun(cfg, None, progress=False)
    return run, run.run()


def test_crawling_maps_more_of_the_target_than_standing_still() -> None:
    """SITL, latched start, 60 s of mapping: with the crawl on, every module steps (its
    gripper reports the steps, the capture app takes none of them for a lost latch) and
    the true coverage beats the same run with the modules standing where they latched,
    at the same reconstruction error bound (RMS ≤ 1 cm)."""
    _, s = _latched_run(70.0)
    _, still = _latched_run(70.0, AUTO=False)
    crawl = s["crawl"]
    assert min(crawl["steps"]) >= 5 and still["crawl"]["steps"] == [0, 0, 0]
    assert not s["safe_reasons"]
    assert s["map"]["coverage"] > still["map"]["coverage"] + 0.1
    assert s["map"]["rms_m"] <= 0.01
    assert all(e > 0 for e in crawl["grip_energy_j"])


def test_with_a_module_lost_the_others_take_its_share_over() -> None:
    """Issue 17's goal with one module lost before mapping: module 2 goes silent 1.3 s into
    MAPPING; its claims and cells lapse, modules 1 and 3 crawl on and map at least 75 % of
    the true surface within the 600 s mapping phase."""
    from sim.sitl.config import SitlConfig, parse_fault
    from sim.sitl.runner import SitlRun

    cfg = SitlConfig(start="latched", max_s=615.0, mapping_s=600.0, plots=False,
                     faults=(parse_fault("lose-module=2@12"),))  # fmt: skip
    s = SitlRun(cfg, None, progress=False).run()
    assert s["lost_modules"] == [2]
    steps = s["crawl"]["steps"]
    assert steps[1] <= 1 and min(steps[0], steps[2]) >= 50
    assert s["map"]["coverage"] >= 0.75 and s["map"]["rms_m"] <= 0.01
