"""Target features inside a module box: the contacts a box's own corners cannot see.

A module box touching the convex target first touches it in one of three ways: a box
corner on a target face, a target vertex on a box face, or a target edge across a box
edge. The stepper finds the first with the box corners as points against the target;
this module finds the other two, in the target frame T:

- a target vertex inside the box: contact point the vertex, depth its distance to the
  nearest box face;
- a target edge that passes through the box with both ends outside it: two contact
  points, the ends of its chord in the box, each with its depth below the box face the
  edge pressed into (the face nearest the chord's midpoint). A line contact is thus
  carried by its two ends, as a face-on-face contact is carried by the box's corners:
  an edge lying flat on a face pushes symmetrically (no spurious torque), a tilted one
  harder at its deeper end, and the split changes continuously with the tilt.

The contact normal ``n`` follows the stepper's convention for the target: the force on
the module is ``+f_N n`` — minus the outward normal of the box face nearest the point.
For a vertex row the depth is, to first order, the box displacement along ``n`` that
removes the overlap of that point, so K·depth^1.5 derives from the potential
K·depth^2.5/2.5; an edge row is exact in that sense for an edge parallel to its face (the
chord's ends slide along a tilted edge as the box moves). Force and reaction act at the
same point, so momentum is conserved like at the corner contacts.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def _depth_in_box(u0, u1, u2, h0, h1, h2):
    """(depth, face axis, face sign) of box-frame point u; depth < 0 outside."""
    d0 = h0 - abs(u0)
    d1 = h1 - abs(u1)
    d2 = h2 - abs(u2)
    if d0 <= d1 and d0 <= d2:
        return d0, 0, 1.0 if u0 >= 0.0 else -1.0
    if d1 <= d2:
        return d1, 1, 1.0 if u1 >= 0.0 else -1.0
    return d2, 2, 1.0 if u2 >= 0.0 else -1.0


@njit(cache=True)
def target_features_in_box(half, R, c, verts, edges, out):
    """Target vertices inside, and target edges through, a box; returns the row count.

    half (3,) box half extents (m); R (3, 3) box axes in T as columns (R_TB); c (3,) box
    centre in T (m); verts (V, 3) target vertices in T (m); edges (E, 2) vertex indices.
    out (V + 2E, 7) rows [point_T (3), depth (m) > 0, n_T (3)] filled from row 0.
    """
    h0, h1, h2 = half[0], half[1], half[2]
    nv = verts.shape[0]
    count = 0
    for k in range(nv):
        px, py, pz = verts[k, 0] - c[0], verts[k, 1] - c[1], verts[k, 2] - c[2]
        u0 = R[0, 0] * px + R[1, 0] * py + R[2, 0] * pz
        u1 = R[0, 1] * px + R[1, 1] * py + R[2, 1] * pz
        u2 = R[0, 2] * px + R[1, 2] * py + R[2, 2] * pz
        depth, ax, sg = _depth_in_box(u0, u1, u2, h0, h1, h2)
        if depth > 0.0:
            out[count, 0], out[count, 1], out[count, 2] = verts[k, 0], verts[k, 1], verts[k, 2]
            out[count, 3] = depth
            out[count, 4] = -sg * R[0, ax]
            out[count, 5] = -sg * R[1, ax]
            out[count, 6] = -sg * R[2, ax]
            count += 1
    for e in range(edges.shape[0]):
        count += _edge_through_box(half, R, c, verts, edges[e, 0], edges[e, 1], out, count)
    return count


def feature_capacity(n_vertices: int, n_edges: int) -> int:
    """Rows ``target_features_in_box`` may fill for a target of V vertices and E edges."""
    return n_vertices + 2 * n_edges


@njit(cache=True, inline="always")
def _edge_through_box(half, R, c, verts, ia, ib, out, row):
    """Rows for edge (ia, ib) if it passes through the box with both ends outside: the two
    ends of its chord in the box, each with its depth below the box face the chord's
    midpoint is nearest to (the face the edge pressed into), along that face's inward
    normal. Returns the number of rows written (0–2) from ``out[row]``."""
    a0, a1, a2 = verts[ia, 0] - c[0], verts[ia, 1] - c[1], verts[ia, 2] - c[2]
    b0, b1, b2 = verts[ib, 0] - c[0], verts[ib, 1] - c[1], verts[ib, 2] - c[2]
    ua = (
        R[0, 0] * a0 + R[1, 0] * a1 + R[2, 0] * a2,
        R[0, 1] * a0 + R[1, 1] * a1 + R[2, 1] * a2,
        R[0, 2] * a0 + R[1, 2] * a1 + R[2, 2] * a2,
    )
    ub = (
        R[0, 0] * b0 + R[1, 0] * b1 + R[2, 0] * b2,
        R[0, 1] * b0 + R[1, 1] * b1 + R[2, 1] * b2,
        R[0, 2] * b0 + R[1, 2] * b1 + R[2, 2] * b2,
    )
    if _depth_in_box(ua[0], ua[1], ua[2], half[0], half[1], half[2])[0] > 0.0:
        return 0  # an end inside: the vertex row covers it
    if _depth_in_box(ub[0], ub[1], ub[2], half[0], half[1], half[2])[0] > 0.0:
        return 0
    # clip u(t) = ua + t (ub - ua), t in [0, 1], to the three slabs |u_k| <= h_k
    t0, t1 = 0.0, 1.0
    for k in range(3):
        du = ub[k] - ua[k]
        if du == 0.0:
            if abs(ua[k]) >= half[k]:
                return 0
            continue
        s0 = (-half[k] - ua[k]) / du
        s1 = (half[k] - ua[k]) / du
        if s0 > s1:
            s0, s1 = s1, s0
        t0 = max(t0, s0)
        t1 = min(t1, s1)
        if t0 >= t1:
            return 0
    tm = 0.5 * (t0 + t1)
    dm, ax, sg = _depth_in_box(
        ua[0] + tm * (ub[0] - ua[0]),
        ua[1] + tm * (ub[1] - ua[1]),
        ua[2] + tm * (ub[2] - ua[2]),
        half[0],
        half[1],
        half[2],
    )
    if dm <= 0.0:
        return 0
    n = 0
    for end in range(2):
        t = t0 if end == 0 else t1
        depth = half[ax] - sg * (ua[ax] + t * (ub[ax] - ua[ax]))
        if depth <= 0.0:
            continue
        for m in range(3):
            out[row + n, m] = verts[ia, m] + t * (verts[ib, m] - verts[ia, m])
            out[row + n, 4 + m] = -sg * R[m, ax]
        out[row + n, 3] = depth
        n += 1
    return n
