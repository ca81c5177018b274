"""The flight map judged against the true target (SITL only; the flight never sees this).

``true_coverage``: the target's surface (the convex hull of the plant's target vertices,
``T`` frame) is sampled uniformly by area (``n`` points from a seeded generator); a
sample is mapped when a map point lies within ``radius_m`` of it. The covered fraction
is the area-weighted coverage, with a Monte-Carlo standard error ``sqrt(c (1 − c) / n)``
(0.35 % at n = 20,000). The whole surface counts as reachable: on a convex target a
crawling module can stand anywhere; what none of them has seen counts as unmapped.

``reconstruction_error``: the distance of each map point to the true surface, from the
hull's half-spaces ``n_f · x + d_f ≤ 0``: ``|max_f (n_f · x + d_f)|`` — exact for a point
inside the hull and for one outside over a face; outside beyond an edge or corner it is
the distance to the nearest face plane, a lower bound.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, cKDTree


def surface_samples(vertices_T: np.ndarray, n: int, seed: int = 0) -> np.ndarray:
    """``n`` points (n, 3) uniform by area on the convex hull of ``vertices_T`` (V, 3)."""
    hull = ConvexHull(vertices_T)
    tri = vertices_T[hull.simplices]  # (F, 3, 3)
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    rng = np.random.default_rng(seed)
    f = rng.choice(len(tri), size=n, p=area / area.sum())
    u, v = rng.random(n), rng.random(n)
    flip = u + v > 1.0
    u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
    t = tri[f]
    return t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])


def surface_distance(points_T: np.ndarray, vertices_T: np.ndarray) -> np.ndarray:
    """Distance (K,) of each point to the hull's surface (see the module docstring)."""
    eq = ConvexHull(vertices_T).equations  # (F, 4), outward normals
    return np.abs(np.max(points_T @ eq[:, :3].T + eq[:, 3], axis=1))


def true_coverage(
    points_T: np.ndarray, vertices_T: np.ndarray, radius_m: float, n: int = 20_000
) -> float:
    """Area-weighted fraction of the true surface with a map point within ``radius_m``."""
    if not len(points_T):
        return 0.0
    samples = surface_samples(vertices_T, n)
    d, _ = cKDTree(points_T).query(samples, distance_upper_bound=radius_m)
    return float(np.mean(np.isfinite(d)))


def map_truth(
    points_T: np.ndarray, vertices_T: np.ndarray, radius_m: float
) -> dict[str, float | int | None]:
    """``coverage`` (area-weighted), ``rms_m`` and ``p95_m`` of the map points' distance
    to the true surface, ``points`` (None errors for an empty map)."""
    pts = np.asarray(points_T, dtype=float).reshape(-1, 3)
    if not len(pts):
        return {"coverage": 0.0, "rms_m": None, "p95_m": None, "points": 0}
    d = surface_distance(pts, vertices_T)
    return {
        "coverage": round(true_coverage(pts, vertices_T, radius_m), 6),
        "rms_m": round(float(np.sqrt(np.mean(d**2))), 6),
        "p95_m": round(float(np.percentile(d, 95.0)), 6),
        "points": len(pts),
    }
