"""Signed distance, penetration depth and normal against coal, an independent GJK/EPA library.

12,000 random configurations (6,000 spheres, 6,000 boxes) against 40 random convex polyhedra
(random points on random ellipsoids → hull; plus boxes and a cube with extra coplanar points,
so coplanar-facet merging is exercised). Positions are drawn so that about half the cases
overlap, including sphere centres deep inside the target.

Tolerance (relative + absolute): |d - d_coal| <= 1e-9 * (|d_coal| + L), L the polyhedron's
bounding radius (~0.3–1 m), and |n - n_coal| <= 1e-9 for the unit normals. coal runs with
gjk_tolerance = epa_tolerance = 1e-14 (its defaults, 1e-6, are too loose for this comparison).
"""

from __future__ import annotations

import coal
import numpy as np
from scipy.spatial.transform import Rotation

from sim.physics.contact.polyhedron import box_vertices, compile_polyhedron
from sim.physics.contact.queries import box_vs_polyhedron, sphere_vs_polyhedron
from tests.sim.contact._coal_ref import coal_convex, coal_signed_distance

TOL = 1e-9
N_POLY = 40
PER_POLY = 150  # per shape kind: 40 * 150 * 2 = 12,000 configurations


def _random_polyhedra(rng: np.random.Generator) -> list[np.ndarray]:
    out = []
    for _ in range(N_POLY - 2):
        nv = int(rng.integers(5, 31))
        pts = rng.normal(size=(nv, 3))
        pts /= np.linalg.norm(pts, axis=1)[:, None]
        out.append(pts * rng.uniform(0.3, 1.0, 3) + rng.uniform(-0.1, 0.1, 3))
    out.append(box_vertices([0.575, 0.575, 0.575]))  # the SPEC §3.6 target
    cube = box_vertices([0.5, 0.3, 0.4])
    face_pts = np.array([[0.5, 0.0, 0.0], [0.0, 0.3, 0.1], [0.2, 0.1, 0.4], [0.0, 0.0, 0.0]])
    out.append(np.vstack([cube, face_pts]))  # coplanar and interior points
    return out


def test_spheres_and_boxes_match_coal() -> None:
    """12,000 cases: distance / depth and normal equal coal's to 1e-9 (see module docstring)."""
    rng = np.random.default_rng(20261213)
    worst_d = 0.0
    worst_n = 0.0
    n_pen = 0
    for pts in _random_polyhedra(rng):
        poly = compile_polyhedron(pts)
        target = coal_convex(poly)
        L = poly.scale
        centers = rng.uniform(-0.9, 0.9, (PER_POLY, 3)) * L
        radius = float(rng.uniform(0.001, 0.3))
        sd, n, _ = sphere_vs_polyhedron(centers, radius, poly)
        sphere = coal.Sphere(radius)
        for i in range(PER_POLY):
            d_ref, n_ref = coal_signed_distance(target, sphere, np.eye(3), centers[i])
            worst_d = max(worst_d, abs(sd[i] - d_ref) / (abs(d_ref) + L))
            worst_n = max(worst_n, float(np.linalg.norm(n[i] - n_ref)))
            n_pen += d_ref < 0
        for _ in range(PER_POLY):
            R = Rotation.random(random_state=int(rng.integers(1 << 31))).as_matrix()
            half = rng.uniform(0.02, 0.4, 3) * L
            p = rng.uniform(-0.9, 0.9, 3) * L
            d, nb, wb, wt = box_vs_polyhedron(half, R, p, poly)
            d_ref, n_ref = coal_signed_distance(target, coal.Box(*(2 * half)), R, p)
            worst_d = max(worst_d, abs(d - d_ref) / (abs(d_ref) + L))
            worst_n = max(worst_n, float(np.linalg.norm(nb - n_ref)))
            np.testing.assert_allclose(wb - wt, d * nb, atol=1e-12 * L)
            n_pen += d_ref < 0
    assert worst_d <= TOL, f"worst relative distance error {worst_d:.3e}"
    assert worst_n <= TOL, f"worst normal error {worst_n:.3e}"
    total = N_POLY * PER_POLY * 2
    print(f"{n_pen} of {total} overlap; worst d {worst_d:.2e}, n {worst_n:.2e}")
    assert 0.25 * total < n_pen < 0.75 * total, f"{n_pen} of {total} overlap: not a mixed sample"
