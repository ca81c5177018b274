"""Target vertices and edges inside a module box (``box_features``): complete at first touch
(against coal, an independent GJK/EPA library), exact depths (against dense sampling and
the definition), and the normal convention the stepper's force uses."""

from __future__ import annotations

import coal
import numpy as np
from scipy.spatial.transform import Rotation

from sim.physics.contact.box_features import feature_capacity, target_features_in_box
from sim.physics.contact.polyhedron import compile_polyhedron
from tests.sim.contact._coal_ref import coal_convex, coal_signed_distance
from tests.sim.contact.test_queries_vs_coal import _random_polyhedra


def _corners(half: np.ndarray, R: np.ndarray, p: np.ndarray) -> np.ndarray:
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    return p + (signs * half) @ R.T


def _features(half, R, p, poly) -> np.ndarray:
    out = np.zeros((feature_capacity(poly.vertices.shape[0], poly.edges.shape[0]), 7))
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
    """Reference: the definitions, checked independently. A vertex row: the point is a
    target vertex, its depth the distance to the nearest box face, and moving the box by ε
    along the normal reduces it by ε (the normal is the force's separating direction). An
    edge row: the point is an end of the edge's chord through the box, found by dense
    sampling of the edge (20,001 points), and its depth is the distance below the box face
    nearest the chord's midpoint, whose inward normal is the row's normal."""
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
                if np.any(np.all(np.abs(poly.vertices - point) < 1e-15 * L, 1)):
                    checked_vertices += 1
                    assert abs(_depth(half, R, p, point[None])[0] - depth) < 1e-12 * L
                    eps = 1e-7 * L
                    moved = _depth(half, R, p + eps * n, point[None])[0]
                    assert abs(moved - (depth - eps)) < 1e-6 * eps
                    continue
                a, b = poly.vertices[poly.edges].transpose(1, 0, 2)
                t = np.einsum("ij,ij->i", point - a, b - a) / np.einsum("ij,ij->i", b - a, b - a)
                off = np.linalg.norm(a + t[:, None] * (b - a) - point, axis=1)
                e = int(np.argmin(off))
                assert off[e] < 1e-12 * L and -1e-12 <= t[e] <= 1 + 1e-12
                ts = np.linspace(0, 1, 20001)
                inside = ts[_depth(half, R, p, a[e] + ts[:, None] * (b[e] - a[e])) > 0]
                # a chord end lies on the box's surface
                assert abs(_depth(half, R, p, point[None])[0]) < 1e-12 * L
                if len(inside) < 3:
                    continue  # a chord shorter than the sampling step: nothing to compare
                step = 1 / 20000
                assert min(abs(t[e] - inside[0]), abs(t[e] - inside[-1])) <= step
                mid = a[e] + 0.5 * (inside[0] + inside[-1]) * (b[e] - a[e])
                u_mid = (mid - p) @ R
                face_d = np.concatenate([half - u_mid, half + u_mid])  # the six faces
                if np.sort(face_d)[1] - face_d.min() < 4 * step * np.linalg.norm(b[e] - a[e]):
                    continue  # two faces as near as the sampling resolves: cannot tell
                ax = int(np.argmin(half - np.abs(u_mid)))
                face_n = -np.sign(u_mid[ax]) * R[:, ax]
                np.testing.assert_allclose(n, face_n, atol=1e-12)
                u = (point - p) @ R
                assert abs(depth - (half[ax] - np.sign(u_mid[ax]) * u[ax])) < 1e-12 * L
                checked_edges += 1
    assert checked_edges > 100 and checked_vertices > 100


def test_edge_lying_on_a_face_pushes_at_both_ends_of_its_chord() -> None:
    """Reference: statics of a line load — a target edge pressed flat into a box face
    (parallel to it, across the whole box) is carried by the two ends of its chord through
    the box, each at the depth the edge sits below the face, along the face's inward
    normal, symmetric about the box's mid-plane: the resultant has no torque about the box.
    Tilting the edge shifts load to the deeper end."""
    ridge = [[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]
    back = [[sx * 0.4, 0.4, sz * 1.0] for sx in (-1, 1) for sz in (-1, 1)]
    poly = compile_polyhedron(np.array(ridge + back))  # a wedge, ridge on the z axis, y >= 0
    half = np.array([0.05, 0.05, 0.05])
    R = Rotation.from_euler("y", 30, degrees=True).as_matrix()  # the ridge stays in the face
    p = np.array([0.01, -0.05 + 0.002, 0.3])  # front face 2 mm behind the ridge
    rows = _features(half, R, p, poly)
    assert len(rows) == 2
    np.testing.assert_allclose(rows[:, 3], 0.002, atol=1e-12)
    np.testing.assert_allclose(rows[:, 4:], [[0.0, -1.0, 0.0]] * 2, atol=1e-12)
    # the chord is centred where the ridge crosses the box's mid-plane u_z = 0
    mid = rows[:, :3].mean(0)
    np.testing.assert_allclose(mid, [0.0, 0.0, 0.3 + 0.01 * np.tan(np.radians(30))], atol=1e-12)
    R_tilt = Rotation.from_euler("yx", [30, 0.5], degrees=True).as_matrix()
    tilted = _features(half, R_tilt, p, poly)
    assert len(tilted) == 2 and abs(tilted[0, 3] - tilted[1, 3]) > 1e-4
