"""Target features inside a module box: the contacts a box's own corners cannot see.

A module box touching the convex target first touches it in one of three ways: a box
corner on a target face, a target vertex on a box face, or a target edge across a box
edge. The stepper finds the first with the box corners as points against the target;
this module finds the other two, in the target frame T:

- a target vertex inside the box: contact point the vertex, depth its distance to the
  nearest box face;
- a target edge that passes through the box with both ends outside it: contact point
  the edge's deepest point in the box, depth that point's distance to the nearest box
  face (the maximum over the edge of a concave piecewise-linear function, found exactly
  among its breakpoints).

The contact normal ``n`` follows the stepper's convention for the target: the force on
the module is ``+f_N n`` — minus the outward normal of the box face nearest the point.
The depth is, to first order, the box displacement along ``n`` that removes the overlap
of that point, so K·depth^1.5 derives from the potential K·depth^2.5/2.5 (the maximum in
the edge case obeys the envelope theorem), and force and torque about the point conserve
momentum like the corner contacts.
"""

from __future__ import annotations

import math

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
    out (V + E, 7) rows [point_T (3), depth (m) > 0, n_T (3)] filled from row 0.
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


@njit(cache=True, inline="always")
def _edge_through_box(half, R, c, verts, ia, ib, out, row):
    """Write the deepest point of edge (ia, ib) in the box to ``out[row]`` if the edge
    passes through the box with both ends outside; returns 1 if written, else 0."""
    a = (verts[ia, 0] - c[0], verts[ia, 1] - c[1], verts[ia, 2] - c[2])
    b = (verts[ib, 0] - c[0], verts[ib, 1] - c[1], verts[ib, 2] - c[2])
    ua = (
        R[0, 0] * a[0] + R[1, 0] * a[1] + R[2, 0] * a[2],
        R[0, 1] * a[0] + R[1, 1] * a[1] + R[2, 1] * a[2],
        R[0, 2] * a[0] + R[1, 2] * a[1] + R[2, 2] * a[2],
    )
    ub = (
        R[0, 0] * b[0] + R[1, 0] * b[1] + R[2, 0] * b[2],
        R[0, 1] * b[0] + R[1, 1] * b[1] + R[2, 1] * b[2],
        R[0, 2] * b[0] + R[1, 2] * b[1] + R[2, 2] * b[2],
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
    # depth(t) = min_k (h_k - |u_k(t)|) is concave: its maximum on [t0, t1] is at an end or
    # a breakpoint (a zero of u_k, or where two of the six linear pieces cross). Where the
    # maximum is a plateau (an edge lying flat on a face) its ends are candidates too, and
    # the contact goes to its middle: a line load's resultant, no spurious torque.
    best = -math.inf
    for sweep in range(2):
        lo_t = math.inf
        hi_t = -math.inf
        for cand in range(2 + 3 + 12):
            t = _candidate(cand, t0, t1, ua, ub, half)
            if not (t0 <= t <= t1):  # outside, or NaN
                continue
            d = _depth_in_box(
                ua[0] + t * (ub[0] - ua[0]),
                ua[1] + t * (ub[1] - ua[1]),
                ua[2] + t * (ub[2] - ua[2]),
                half[0],
                half[1],
                half[2],
            )[0]
            if sweep == 0:
                best = max(best, d)
            elif d >= best - 1e-12 * (half[0] + half[1] + half[2]):
                lo_t = min(lo_t, t)
                hi_t = max(hi_t, t)
        if best <= 0.0:
            return 0
    t = 0.5 * (lo_t + hi_t)
    u0 = ua[0] + t * (ub[0] - ua[0])
    u1 = ua[1] + t * (ub[1] - ua[1])
    u2 = ua[2] + t * (ub[2] - ua[2])
    depth, ax, sg = _depth_in_box(u0, u1, u2, half[0], half[1], half[2])
    for m in range(3):
        out[row, m] = verts[ia, m] + t * (verts[ib, m] - verts[ia, m])
        out[row, 4 + m] = -sg * R[m, ax]
    out[row, 3] = depth
    return 1


@njit(cache=True, inline="always")
def _candidate(cand, t0, t1, ua, ub, half):
    """Candidate parameter number ``cand`` (0..16) for the maximum of the depth along the
    edge u(t) = ua + t (ub − ua): the clipped ends, the zeros of u_k, and the crossings
    h_j − s_j u_j(t) = h_k − s_k u_k(t) of two linear pieces; NaN when it does not exist."""
    if cand == 0:
        return t0
    if cand == 1:
        return t1
    if cand < 5:
        k = cand - 2
        du = ub[k] - ua[k]
        return -ua[k] / du if du != 0.0 else math.nan
    j = cand - 5  # pair p (0: axes 0-1, 1: 0-2, 2: 1-2), signs sj, sk
    p = j // 4
    sj = 1.0 if j & 1 else -1.0
    sk = 1.0 if j & 2 else -1.0
    kj = 0 if p < 2 else 1
    kk = 1 if p == 0 else 2
    c0 = (half[kj] - sj * ua[kj]) - (half[kk] - sk * ua[kk])
    c1 = -sj * (ub[kj] - ua[kj]) + sk * (ub[kk] - ua[kk])
    return -c0 / c1 if c1 != 0.0 else math.nan
