"""Polyhedron compilation, input validation, broad phase and geometric consistency.

References: the geometry of a cube (closed form), the definition of the signed distance
(hypothesis: random polyhedra and points), and exhaustive evaluation for the broad phase.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from sim.physics.contact.polyhedron import box_vertices, compile_polyhedron
from sim.physics.contact.queries import (
    box_vs_polyhedron,
    broad_phase_spheres,
    sphere_vs_polyhedron,
)


def test_cube_compiles_to_six_faces_twelve_edges() -> None:
    """A box's 12 hull triangles merge into 6 faces; extra face/interior points change nothing."""
    extra = np.array([[0.5, 0.0, 0.0], [0.0, 0.0, 0.0], [0.2, 0.3, 0.4]])
    poly = compile_polyhedron(np.vstack([box_vertices([0.5, 0.3, 0.4]), extra]))
    assert poly.normals.shape == (6, 3) and poly.edges.shape == (12, 2)
    assert len(poly.vertices) == 8
    np.testing.assert_allclose(np.sort(poly.offsets), [0.3, 0.3, 0.4, 0.4, 0.5, 0.5])
    np.testing.assert_allclose(poly.aabb_max, [0.5, 0.3, 0.4])
    assert poly.sphere_radius == pytest.approx(np.sqrt(0.5**2 + 0.3**2 + 0.4**2))


@pytest.mark.parametrize(
    ("pts", "match"),
    [
        (np.zeros((3, 3)), "at least 4"),
        (np.zeros((5, 2)), "shape"),
        (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]]), "coplanar"),
        (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, np.nan]]), "finite"),
    ],
)
def test_bad_vertices_rejected_with_field_name(pts: np.ndarray, match: str) -> None:
    """Degenerate or non-finite input raises ValueError naming ``vertices_T``."""
    with pytest.raises(ValueError, match=match) as err:
        compile_polyhedron(pts)
    assert "vertices_T" in str(err.value)


def test_bad_half_extents_and_radius_rejected() -> None:
    """box_vertices and sphere_vs_polyhedron name the bad field."""
    with pytest.raises(ValueError, match="half_extents"):
        box_vertices([1.0, -1.0, 1.0])
    poly = compile_polyhedron(box_vertices([1.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match="radius_m"):
        sphere_vs_polyhedron(np.zeros((1, 3)), -1.0, poly)
    with pytest.raises(ValueError, match="centers_T"):
        sphere_vs_polyhedron(np.zeros((1, 2)), 0.1, poly)
    with pytest.raises(ValueError, match="centers_T"):
        sphere_vs_polyhedron(np.array([[0.0, np.inf, 0.0]]), 0.1, poly)
    with pytest.raises(ValueError, match="R_TB"):
        box_vs_polyhedron([0.1] * 3, np.diag([1.0, 1.0, -1.0]), np.zeros(3), poly)
    with pytest.raises(ValueError, match="R_TB"):
        box_vs_polyhedron([0.1] * 3, 1.01 * np.eye(3), np.zeros(3), poly)
    with pytest.raises(ValueError, match="half_extents"):
        box_vs_polyhedron([0.1, 0.0, 0.1], np.eye(3), np.zeros(3), poly)
    with pytest.raises(ValueError, match="p_T"):
        box_vs_polyhedron([0.1] * 3, np.eye(3), [0.0, np.nan, 0.0], poly)


def test_cube_closed_form_distances() -> None:
    """Face, edge, vertex regions and the inside of a cube: closed-form signed distances."""
    poly = compile_polyhedron(box_vertices([0.575] * 3))
    c = np.array([[1.0, 0.1, 0.2], [1.0, 1.0, 0.0], [1.0, 1.0, 1.0], [0.5, 0.1, 0.0]])
    sd, n, cp = sphere_vs_polyhedron(c, 0.01, poly)
    a = 0.425
    np.testing.assert_allclose(sd, [a - 0.01, a * np.sqrt(2) - 0.01, a * np.sqrt(3) - 0.01, -0.085])
    np.testing.assert_allclose(n[1], [2**-0.5, 2**-0.5, 0.0])
    np.testing.assert_allclose(cp[3], [0.575, 0.1, 0.0])


def test_broad_phase_culls_only_far_nodes() -> None:
    """Every culled sphere is farther than the margin (exhaustive check over 2,000 points)."""
    rng = np.random.default_rng(3)
    poly = compile_polyhedron(box_vertices([0.575] * 3))
    c = rng.uniform(-3.0, 3.0, (2000, 3))
    idx = broad_phase_spheres(c, 0.0005, poly, margin_m=0.01)
    sd, _, _ = sphere_vs_polyhedron(c, 0.0005, poly)
    culled = np.setdiff1d(np.arange(len(c)), idx)
    assert len(culled) > 1500
    assert np.all(sd[culled] > 0.01)


finite = st.floats(-2.0, 2.0, allow_nan=False, width=64)


@settings(max_examples=150, deadline=None)
@given(
    pts=arrays(np.float64, (12, 3), elements=st.floats(-1.0, 1.0, allow_nan=False)),
    q=arrays(np.float64, (8, 3), elements=finite),
)
def test_signed_distance_is_consistent(pts: np.ndarray, q: np.ndarray) -> None:
    """Outside: sd = |p - closest| and closest is on the boundary; inside: moving p by the
    depth along the normal lands on the surface (definition of signed distance)."""
    try:
        poly = compile_polyhedron(pts)
    except ValueError:
        return  # degenerate hull (rejected by validation, tested above)
    sd, n, cp = sphere_vs_polyhedron(q, 0.0, poly)
    for i in range(len(q)):
        # rounding scales with the coordinates involved: the body's and the query point's
        tol = 1e-9 * (poly.scale + float(np.linalg.norm(q[i])))
        # the closest point lies on the boundary: inside all faces, on at least one
        s = poly.normals @ cp[i] - poly.offsets
        assert s.max() == pytest.approx(0.0, abs=tol)
        np.testing.assert_allclose(np.linalg.norm(n[i]), 1.0, atol=1e-12)
        if sd[i] > 0:
            assert np.linalg.norm(q[i] - cp[i]) == pytest.approx(sd[i], abs=tol)
            # no vertex is closer than the claimed distance
            assert np.min(np.linalg.norm(poly.vertices - q[i], axis=1)) >= sd[i] - tol
        else:
            moved = q[i] - sd[i] * n[i]
            assert (poly.normals @ moved - poly.offsets).max() == pytest.approx(0.0, abs=tol)
            assert -sd[i] >= 0.0


def test_box_broad_phase_never_culls_a_near_box() -> None:
    """A culled box is farther than the reach (exact distance from box_vs_polyhedron)."""
    from scipy.spatial.transform import Rotation

    from sim.physics.contact.queries import box_may_touch_kernel

    rng = np.random.default_rng(4)
    poly = compile_polyhedron(box_vertices([0.575] * 3))
    culled = 0
    for _ in range(300):
        half = rng.uniform(0.05, 0.2, 3)
        p = rng.uniform(-2.5, 2.5, 3)
        R = Rotation.random(random_state=int(rng.integers(1 << 31))).as_matrix()
        if not box_may_touch_kernel(half, p, poly.sphere_center, poly.sphere_radius, 0.05):
            culled += 1
            assert box_vs_polyhedron(half, R, p, poly)[0] > 0.05
    assert culled > 100


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-5, 5)),
        min_size=8,
        max_size=8,
    )
)
def test_contact_params_validator(values: list) -> None:
    """validate_contact_params accepts exactly the physical parameter sets and otherwise
    names the offending field (``contact.<name>``)."""
    from sim.physics.contact.params import ContactParams, validate_contact_params

    prm = ContactParams(*values)
    v = [float(x) for x in values]
    ok = (
        all(np.isfinite(v))
        and all(v[i] > 0 for i in (0, 1, 5, 6, 7))
        and v[2] >= 0
        and v[4] >= 0
        and v[3] >= v[4]
    )
    if ok:
        assert validate_contact_params(prm) == ContactParams(*v)
    else:
        with pytest.raises(ValueError, match=r"contact\.\w+: expected"):
            validate_contact_params(prm)


# a corner tetrahedron whose "zero" coordinates are 2.4e-193 (their squares underflow)
_TINY_CORNER_TETRAHEDRON = np.full((10, 3), 2.4299412e-193)
_TINY_CORNER_TETRAHEDRON[[0, 1, 3], [2, 0, 1]] = 1.0


@settings(max_examples=100, deadline=None)
@given(
    pts=arrays(np.float64, (10, 3), elements=st.floats(-1.0, 1.0, allow_nan=False)),
    half=arrays(np.float64, (3,), elements=st.floats(0.02, 0.5)),
    rotvec=arrays(np.float64, (3,), elements=st.floats(-3.0, 3.0)),
    p=arrays(np.float64, (3,), elements=st.floats(-1.5, 1.5)),
)
@example(  # found by hypothesis: touching, the feature distance's square underflows to 0
    pts=_TINY_CORNER_TETRAHEDRON,
    half=np.array([0.5, 0.5, 0.5]),
    rotvec=np.zeros(3),
    p=np.zeros(3),
)
def test_box_signed_distance_is_consistent(pts, half, rotvec, p) -> None:
    """Definition of the signed distance between convex sets: separated, the witnesses are
    |d| apart; overlapping, translating the box by depth along the normal leaves it touching
    (signed distance 0) — the minimum translation distance."""
    from scipy.spatial.transform import Rotation

    try:
        poly = compile_polyhedron(pts)
    except ValueError:
        return
    R = Rotation.from_rotvec(rotvec).as_matrix()
    sd, n, wb, wt = box_vs_polyhedron(half, R, p, poly)
    tol = 1e-9 * (poly.scale + np.linalg.norm(half))
    assert np.linalg.norm(n) == pytest.approx(1.0, abs=1e-12)
    if sd > 0:
        assert np.linalg.norm(wb - wt) == pytest.approx(sd, abs=tol)
        assert (poly.normals @ wt - poly.offsets).max() == pytest.approx(0.0, abs=tol)
    else:
        sd2, _, _, _ = box_vs_polyhedron(half, R, p - sd * n, poly)
        assert sd2 == pytest.approx(0.0, abs=tol)
