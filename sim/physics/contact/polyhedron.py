"""Compile a convex polyhedron (the target shape) into the arrays the contact kernels read.

Compile time may use scipy (``ConvexHull``); the result is plain float64/int64 arrays in the
target body frame ``T`` (metres). The inside test is ``n_f · x <= d_f`` for every face ``f``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull, QhullError

# Two hull facets are the same face when their unit normals differ by less than this and
# their offsets by less than this times the shape's size (dimensionless, relative).
COPLANAR_TOL = 1e-9


class Polyhedron(NamedTuple):
    """A compiled convex polyhedron, all in the target frame ``T``.

    vertices : (V, 3) float64, m — the hull's vertices (interior input points dropped).
    normals : (F, 3) float64 — outward unit face normals, one per merged (coplanar) face.
    offsets : (F,) float64, m — face offsets: a point x is inside iff ``normals @ x <= offsets``.
    edges : (E, 2) int64 — indices into ``vertices`` of the polyhedron's edges (triangulation
        diagonals inside a merged face are not edges and are dropped).
    sphere_center : (3,) float64, m — centre of a bounding sphere (the AABB centre).
    sphere_radius : float, m — radius of that bounding sphere (max vertex distance).
    aabb_min, aabb_max : (3,) float64, m — axis-aligned bounding box in ``T``.
    scale : float, m — the shape's size (bounding-sphere radius), used for tolerances.
    """

    vertices: NDArray[np.float64]
    normals: NDArray[np.float64]
    offsets: NDArray[np.float64]
    edges: NDArray[np.int64]
    sphere_center: NDArray[np.float64]
    sphere_radius: float
    aabb_min: NDArray[np.float64]
    aabb_max: NDArray[np.float64]
    scale: float


def box_vertices(half_extents: ArrayLike) -> NDArray[np.float64]:
    """The 8 corners (8, 3) of an origin-centred box with ``half_extents`` (3,) in metres."""
    h = np.asarray(half_extents, dtype=np.float64)
    if h.shape != (3,) or not np.all(np.isfinite(h)) or np.any(h <= 0.0):
        raise ValueError(f"half_extents: expected 3 finite positive lengths in m, got {h!r}")
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    return signs * h


#: Smallest body the queries accept (bounding radius, m): a micrometre, far below any
#: target or module, far above where float64 rounding of metre-scale coordinates matters.
MIN_SIZE_M = 1e-6


def _validated_points(vertices_T: ArrayLike) -> tuple[np.ndarray, float]:
    """The points as a finite (V, 3) array spanning 3-D, and their bounding radius (m);
    ``ValueError`` naming the field otherwise (see ``compile_polyhedron``)."""
    pts = np.asarray(vertices_T, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"vertices_T: expected an array of shape (V, 3), got shape {pts.shape}")
    if pts.shape[0] < 4:
        raise ValueError(f"vertices_T: expected at least 4 points, got {pts.shape[0]}")
    if not np.all(np.isfinite(pts)):
        bad = np.argwhere(~np.isfinite(pts))[0]
        raise ValueError(
            f"vertices_T: expected finite coordinates, got {pts[bad[0]]!r} at row {bad[0]}"
        )
    pts = _flush_subnormals(pts)
    size = float(np.max(np.linalg.norm(pts - pts.mean(axis=0), axis=1)))
    if size < MIN_SIZE_M:
        raise ValueError(
            f"vertices_T: the points span {size:.3g} m; expected a body of at least "
            f"{MIN_SIZE_M:g} m (bounding radius) — below that the queries' rounding, not the "
            "shape, sets the answer"
        )
    sv = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
    if sv[2] <= 1e-9 * sv[0]:
        raise ValueError(
            "vertices_T: the points are coplanar or collinear (no volume); singular values "
            f"{sv.tolist()}; expected 4 or more points spanning 3-D"
        )
    return pts, size


def _coplanar_groups(eq: np.ndarray, size: float) -> tuple[np.ndarray, list[list[int]]]:
    """Hull facets grouped by (normal, offset): the face of each facet, each face's facets."""
    face_of = np.full(len(eq), -1, dtype=np.int64)
    groups: list[list[int]] = []
    for i in range(len(eq)):
        if face_of[i] >= 0:
            continue
        same = (np.linalg.norm(eq[:, :3] - eq[i, :3], axis=1) < COPLANAR_TOL) & (
            np.abs(eq[:, 3] - eq[i, 3]) < COPLANAR_TOL * size
        )
        same &= face_of < 0
        idx = np.flatnonzero(same)
        face_of[idx] = len(groups)
        groups.append(idx.tolist())
    return face_of, groups


def _face_edges(hull: ConvexHull, face_of: np.ndarray, remap: np.ndarray) -> np.ndarray:
    """(E, 2) edges between different merged faces, in the kept vertices' numbering."""
    edge_set: set[tuple[int, int]] = set()
    for i, simplex in enumerate(hull.simplices):
        for k in range(3):
            j = hull.neighbors[i, k]
            if face_of[i] == face_of[j]:
                continue
            a, b = (int(simplex[m]) for m in range(3) if m != k)
            a, b = int(remap[a]), int(remap[b])
            edge_set.add((min(a, b), max(a, b)))
    return np.array(sorted(edge_set), dtype=np.int64).reshape(-1, 2)


def compile_polyhedron(vertices_T: ArrayLike) -> Polyhedron:
    """Build the convex hull of ``vertices_T`` (V, 3), m, and merge coplanar facets.

    Raises ``ValueError`` naming the field when the points are not a finite (V, 3) array of at
    least 4 points that span 3-D (coplanar or collinear points have no volume) over at least
    ``MIN_SIZE_M``.
    """
    pts, size = _validated_points(vertices_T)
    try:
        hull = ConvexHull(pts)
    except QhullError as exc:  # pragma: no cover - degenerate input already rejected above
        raise ValueError(f"vertices_T: qhull could not build a hull: {exc}") from exc
    eq = hull.equations  # n·x + c <= 0 inside
    face_of, groups = _coplanar_groups(eq, size)
    keep = np.sort(hull.vertices)
    remap = np.full(len(pts), -1, dtype=np.int64)
    remap[keep] = np.arange(len(keep))
    verts = pts[keep].copy()
    normals = np.empty((len(groups), 3))
    offsets = np.empty(len(groups))
    for g, members in enumerate(groups):
        n = eq[members, :3].mean(axis=0)
        n /= np.linalg.norm(n)
        face_verts = pts[np.unique(hull.simplices[members])]
        normals[g] = n
        offsets[g] = float(np.max(face_verts @ n))
    edges = _face_edges(hull, face_of, remap)
    normals, offsets = _flush_subnormals(normals), _flush_subnormals(offsets)
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    center = 0.5 * (lo + hi)
    radius = float(np.max(np.linalg.norm(verts - center, axis=1)))
    return Polyhedron(
        vertices=verts, normals=normals, offsets=offsets, edges=edges, sphere_center=center,
        sphere_radius=radius, aabb_min=lo, aabb_max=hi, scale=radius,
    )  # fmt: skip


def _flush_subnormals(a: np.ndarray) -> np.ndarray:
    """``a`` with subnormal entries (|x| < 2.2e-308) set to 0: the compiled kernels run
    with flush-to-zero arithmetic, where such a value would turn a finite quotient into a
    division by zero; as lengths in metres they are zero."""
    return np.where(np.abs(a) < np.finfo(np.float64).tiny, 0.0, a)
