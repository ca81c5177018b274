"""Closed-form box point query (the fast path of the node–target contact)."""

from __future__ import annotations

import numpy as np

from sim.physics import kernels as kn
from sim.physics.compile import compile_scene
from sim.scenes import load_scene


def test_box_closed_form_matches_exact_polytope_query() -> None:
    """Reference: the contact package's exact point–polytope kernel (itself checked
    against coal). On 20,000 random points around the capture scenes' cube (outside near
    faces, edges and corners, and inside), the clamp/least-depth form gives the same
    signed distance and normal to 1e-12."""
    model, _ = compile_scene(load_scene("capture-spin"))
    lo, hi = np.zeros(3), np.zeros(3)
    assert kn.box_bounds(model.vertices, model.normals, lo, hi)
    rng = np.random.default_rng(3)
    pts = rng.uniform(-1.2, 1.2, size=(20000, 3)) * hi
    args = (model.normals, model.offsets, model.vertices, model.edges, model.contact_tol)
    for p in pts:
        exact = np.array(kn.point_query(p[0], p[1], p[2], *args))
        fast = np.array(kn.point_query_fast(p[0], p[1], p[2], *args, True, lo, hi))
        np.testing.assert_allclose(fast, exact, rtol=0, atol=1e-12)


def test_non_box_polytope_is_not_taken_for_a_box() -> None:
    """A tetrahedron-like polytope (not an axis-aligned box) keeps the general query."""
    verts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    normals = np.array([[0, 0, -1], [0, -1, 0], [-1, 0, 0], [1, 1, 1.0]]) / np.array(
        [[1], [1], [1], [np.sqrt(3)]]
    )
    assert not kn.box_bounds(verts, normals, np.zeros(3), np.zeros(3))
