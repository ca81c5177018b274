"""Target vertices and edges inside a module box (``box_features``): complete at first touch
(against coal, an independent GJK/EPA library), exact depths (against dense sampling and
the definition), and the normal convention the stepper's force uses."""

from __future__ import annotations

import coal
import numpy as np
from scipy.spatial.transform import Rotation

from sim.physics.contact.box_features import target_features_in_box
from sim.physics.contact.polyhedron import compile_polyhedron
from tests.sim.contact._coal_ref import coal_convex, coal_signed_distance
from tests.sim.contact.test_queries_vs_coal import _random_polyhedra


def _corners(half: np.ndarray, R: np.ndarray, p: np.ndarray) -> np.ndarray:
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    return p + (signs * half) @ R.T


def _features(half, R, p, poly) -> np.ndarray:
    out = np.zeros((poly.vertices.shape[0] + poly.edges.shape[0], 7))
    n = target_features_in_box(half, R, p, poly.vertices, poly.edges, out)
    return out[:n]


def _depth(half: np.ndarray, R: np.ndarray, p: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Distance (m) of points x (K, 3) to the nearest box face; < 0 outside (definition)."""
    u = (x - p) @ R
    return np.min(half - np.abs(u), axis=-1)


def test_corners_plus_features_see_every_first_touch_coal() -> None:
    """Reference: coal's signed distance. On 6,000 random box poses near 40 random convex
    polyhedra, with penetrations up to a fifth of the box's smallest half extent (the first
    touch, before a box could pass through the target): the box overlaps the target exactly
    when a box corner is inside it or a target vertex / edge is inside the box; separated
    boxes give no feature rows."""
    rng = np.random.default_rng(1213)
    overlapping = separated = 0
    by_features_only = 0
    for pts in _random_polyhedra(rng):
        poly = compile_polyhedron(pts)
        target = coal_convex(poly)
        L = poly.scale
        kept = 0
        while kept < 150:
            R = Rotation.random(random_state=int(rng.integers(1 << 31))).as_matrix()
            half = rng.uniform(0.02, 0.2, 3) * L
            p = rng.uniform(-1.0, 1.0, 3) * L
            box = coal.Box(*(2 * half))
            d_ref, n_ref = coal_signed_distance(target, box, R, p)
            # slide the box along the normal to a random distance near first touch
            p = p + (rng.uniform(-0.2, 0.2) * half.min() - d_ref) * n_ref
            d_ref, _ = coal_signed_distance(target, box, R, p)
            if not (-0.2 * half.min() < d_ref < 0.2 * half.min()) or abs(d_ref) < 1e-9 * L:
                continue
            kept += 1
            corners_in = np.any(np.max(_corners(half, R, p) @ poly.normals.T - poly.offsets, 1) < 0)
            rows = _features(half, R, p, poly)
            if d_ref < 0:
                overlapping += 1
                assert corners_in or len(rows), f"missed overlap d={d_ref:.3e} at p={p}"
                by_features_only += not corners_in
            else:
                separated += 1
                assert not corners_in and len(rows) == 0
    assert overlapping > 1000 and separated > 1000
    assert by_features_only > 100, "the sample should exercise vertex/edge-only contacts"


def test_feature_depths_are_exact() -> None:
    """Reference: the definition (distance to the nearest box face) at the reported point,
    and dense sampling (20,001 points) of each edge for the maximum along it; the point
    lies on its vertex or edge; moving the box by ε along the normal reduces a vertex
    row's depth by ε (the normal is the separating direction of the force on the box)."""
    rng = np.random.default_rng(7)
    checked_edges = checked_vertices = 0
    for pts in _random_polyhedra(rng)[:20]:
        poly = compile_polyhedron(pts)
        L = poly.scale
        for _ in range(200):
            R = Rotation.random(random_state=int(rng.integers(1 << 31))).as_matrix()
            half = rng.uniform(0.05, 0.5, 3) * L
            p = rng.uniform(-1.0, 1.0, 3) * L
            for row in _features(half, R, p, poly):
                point, depth, n = row[:3], row[3], row[4:]
                assert depth > 0
                assert abs(np.linalg.norm(n) - 1) < 1e-12
                assert abs(_depth(half, R, p, point[None])[0] - depth) < 1e-12 * L
                vert = np.flatnonzero(np.all(np.abs(poly.vertices - point) < 1e-15 * L, 1))
                if len(vert):
                    checked_vertices += 1
                    eps = 1e-7 * L
                    moved = _depth(half, R, p + eps * n, point[None])[0]
                    assert abs(moved - (depth - eps)) < 1e-6 * eps
                    continue
                a, b = poly.vertices[poly.edges].transpose(1, 0, 2)
                t = np.einsum("ij,ij->i", point - a, b - a) / np.einsum("ij,ij->i", b - a, b - a)
                off = np.linalg.norm(a + t[:, None] * (b - a) - point, axis=1)
                e = int(np.argmin(off))
                assert off[e] < 1e-12 * L and -1e-12 <= t[e] <= 1 + 1e-12
                samples = a[e] + np.linspace(0, 1, 20001)[:, None] * (b[e] - a[e])
                best = _depth(half, R, p, samples).max()
                step = np.linalg.norm(b[e] - a[e]) / 20000
                assert best - 1e-12 * L <= depth <= best + step
                checked_edges += 1
    assert checked_edges > 100 and checked_vertices > 100


def test_edge_lying_on_a_face_pushes_at_the_middle_of_the_overlap() -> None:
    """Reference: statics of a uniform line load — a target edge pressed flat into a box
    face (parallel to it, across the whole box) has its resultant at the middle of the
    overlap, at the depth the edge sits below the face, along the face's inward normal."""
    ridge = [[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]
    back = [[sx * 0.4, 0.4, sz * 1.0] for sx in (-1, 1) for sz in (-1, 1)]
    poly = compile_polyhedron(np.array(ridge + back))  # a wedge, ridge on the z axis, y >= 0
    half = np.array([0.05, 0.05, 0.05])
    R = Rotation.from_euler("y", 30, degrees=True).as_matrix()  # the ridge stays in the face
    p = np.array([0.01, -0.05 + 0.002, 0.3])  # front face 2 mm behind the ridge
    rows = _features(half, R, p, poly)
    assert len(rows) == 1
    point, depth, n = rows[0, :3], rows[0, 3], rows[0, 4:]
    assert abs(depth - 0.002) < 1e-12
    np.testing.assert_allclose(n, [0.0, -1.0, 0.0], atol=1e-12)
    # the ridge's chord through the rotated box is centred where it crosses the box's x-y
    # mid-plane (u_z = 0), and the plateau of the depth is symmetric about it
    np.testing.assert_allclose(point, [0.0, 0.0, 0.3 + 0.01 * np.tan(np.radians(30))], atol=1e-12)
