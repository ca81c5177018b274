"""Exact signed-distance queries against a compiled convex polyhedron, in the target frame T.

Sign convention (everywhere in this package): ``signed_distance > 0`` is a gap, ``< 0`` a
penetration whose depth is ``-signed_distance``; ``normal_T`` is a unit vector pointing from the
target to the other shape; the witness points satisfy
``witness_other - witness_target == signed_distance * normal`` (to rounding).

Methods (exact for convex polytopes, no iteration tolerance):

* point vs polytope, outside: if the projection of the point on the face plane it is furthest
  outside of lies in the polytope, the distance is that plane distance (the distance to a convex
  set is at least every face-plane distance); otherwise the closest point lies on an edge, and
  the minimum over all edge segments is exact. Inside: depth = min_f (d_f - n_f·p), attained at
  a face normal (exact penetration depth of a point in a convex polytope).
* sphere = point query minus the radius (the Minkowski sum of the polytope and a ball).
* box vs polytope: separating-axis test over the face normals of both and all edge × edge
  cross products. Overlapping: the penetration depth is the minimum overlap over those axes —
  exact, because the Minkowski difference's faces have normals among them and any other axis
  gives a larger overlap. Separated: the minimum over vertex–polytope (both ways) and
  edge–edge segment distances, which contains every closest-feature pair.

``*_kernel`` functions are ``numba.njit`` and take plain arrays so they can be called from other
compiled code; the plain functions are the Python entry points.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from sim.physics.contact.polyhedron import Polyhedron
from sim.physics.contact.segments import seg_closest_scalar

# Relative tolerance (times the polytope's scale) for "the face projection lies in the polytope".
# Accepting a projection up to this far outside changes the distance by at most tol²/(2·dist).
INSIDE_TOL_REL = 1e-12


@njit(cache=True)
def point_polytope_kernel(px, py, pz, verts, normals, offsets, edges, tol):
    """Signed distance of the point p to the polytope and its closest boundary point.

    Returns (sd, nx, ny, nz, cx, cy, cz, fmax): sd in m (< 0 inside, = -depth), n the unit normal
    from the polytope towards p (inside: the face normal of least depth), c the closest boundary
    point, fmax the face p is furthest outside of (inside: the face of least depth).
    """
    nf = offsets.shape[0]
    smax = -np.inf
    fmax = 0
    for f in range(nf):
        s = normals[f, 0] * px + normals[f, 1] * py + normals[f, 2] * pz - offsets[f]
        if s > smax:
            smax = s
            fmax = f
    nx, ny, nz = normals[fmax, 0], normals[fmax, 1], normals[fmax, 2]
    qx, qy, qz = px - smax * nx, py - smax * ny, pz - smax * nz
    if smax <= 0.0:
        return smax, nx, ny, nz, qx, qy, qz, fmax
    inside = True
    for g in range(nf):
        if g == fmax:
            continue
        if normals[g, 0] * qx + normals[g, 1] * qy + normals[g, 2] * qz - offsets[g] > tol:
            inside = False
            break
    if inside:
        return smax, nx, ny, nz, qx, qy, qz, fmax
    best = np.inf
    bx, by, bz = qx, qy, qz
    for e in range(edges.shape[0]):
        a = edges[e, 0]
        b = edges[e, 1]
        ax, ay, az = verts[a, 0], verts[a, 1], verts[a, 2]
        ex, ey, ez = verts[b, 0] - ax, verts[b, 1] - ay, verts[b, 2] - az
        ee = ex * ex + ey * ey + ez * ez
        t = ((px - ax) * ex + (py - ay) * ey + (pz - az) * ez) / ee
        t = min(max(t, 0.0), 1.0)
        cx, cy, cz = ax + t * ex, ay + t * ey, az + t * ez
        dx, dy, dz = px - cx, py - cy, pz - cz
        d2 = dx * dx + dy * dy + dz * dz
        if d2 < best:
            best = d2
            bx, by, bz = cx, cy, cz
    dist = np.sqrt(best)
    if dist > 0.0:
        nx, ny, nz = (px - bx) / dist, (py - by) / dist, (pz - bz) / dist
    return dist, nx, ny, nz, bx, by, bz, fmax


@njit(cache=True)
def sphere_polytope_kernel(
    centers, radius, idx, verts, normals, offsets, edges, tol, out_sd, out_n, out_c
):
    """For each k, sphere ``centers[idx[k]]`` of ``radius`` vs the polytope, written to row k."""
    for k in range(idx.shape[0]):
        i = idx[k]
        sd, nx, ny, nz, cx, cy, cz, _ = point_polytope_kernel(
            centers[i, 0], centers[i, 1], centers[i, 2], verts, normals, offsets, edges, tol
        )
        out_sd[k] = sd - radius
        out_n[k, 0], out_n[k, 1], out_n[k, 2] = nx, ny, nz
        out_c[k, 0], out_c[k, 1], out_c[k, 2] = cx, cy, cz


@njit(cache=True)
def broad_phase_kernel(centers, reach, sphere_center, sphere_radius, aabb_min, aabb_max, out_idx):
    """Indices of centres within ``reach`` (m) of the bounding sphere and of the AABB.

    Writes candidate indices to ``out_idx[:count]`` and returns count. A culled point is
    farther than ``reach`` from the polytope (both volumes contain it), so culling is exact.
    """
    count = 0
    rr = (sphere_radius + reach) ** 2
    for i in range(centers.shape[0]):
        dx = centers[i, 0] - sphere_center[0]
        dy = centers[i, 1] - sphere_center[1]
        dz = centers[i, 2] - sphere_center[2]
        if dx * dx + dy * dy + dz * dz > rr:
            continue
        out = False
        for j in range(3):
            if centers[i, j] < aabb_min[j] - reach or centers[i, j] > aabb_max[j] + reach:
                out = True
                break
        if out:
            continue
        out_idx[count] = i
        count += 1
    return count


def broad_phase_spheres(
    centers_T: ArrayLike, radius_m: float, poly: Polyhedron, margin_m: float = 0.0
) -> NDArray[np.int64]:
    """Indices (K,) of spheres that may be within ``margin_m`` of the target (others cannot)."""
    c = _as_points(centers_T, "centers_T")
    out = np.empty(c.shape[0], dtype=np.int64)
    n = broad_phase_kernel(
        c,
        float(radius_m) + float(margin_m),
        poly.sphere_center,
        poly.sphere_radius,
        poly.aabb_min,
        poly.aabb_max,
        out,
    )
    return out[:n].copy()


def sphere_vs_polyhedron(
    centers_T: ArrayLike,
    radius_m: float,
    poly: Polyhedron,
    idx: ArrayLike | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Exact signed distance of spheres to the polyhedron (target frame T).

    centers_T (N, 3) m; radius_m >= 0; idx optional (K,) indices to evaluate (e.g. from
    ``broad_phase_spheres``), default all. Returns, one row per evaluated sphere,
    ``signed_distance_m (K,)``, ``normal_T (K, 3)`` (unit, target → sphere) and
    ``closest_point_T (K, 3)`` (on the target surface; the sphere's witness point is
    ``center - radius * normal``).
    """
    c = _as_points(centers_T, "centers_T")
    r = float(radius_m)
    if not np.isfinite(r) or r < 0.0:
        raise ValueError(f"radius_m: expected a finite length >= 0 in m, got {radius_m!r}")
    ii = np.arange(c.shape[0]) if idx is None else np.asarray(idx, dtype=np.int64)
    k = ii.shape[0]
    sd, n, cp = np.empty(k), np.empty((k, 3)), np.empty((k, 3))
    sphere_polytope_kernel(
        c,
        r,
        ii,
        poly.vertices,
        poly.normals,
        poly.offsets,
        poly.edges,
        INSIDE_TOL_REL * poly.scale,
        sd,
        n,
        cp,
    )
    return sd, n, cp


@njit(cache=True, inline="always")
def _sat_axis(ax_i, half, R, p, verts, normals, edges):
    """Candidate axis ax_i (target faces, then the 3 box axes, then target edge e × box axis
    b at nf + 3 + 3 e + b). Returns (ok, kind, ia, ib, ux, uy, uz, ov_pos, ov_neg): kind 0
    target face, 1 box face, 2 edge-edge; ok False for parallel edges (no axis); ov_pos the
    overlap with the box on the +u side of the target, ov_neg on the -u side."""
    nf = normals.shape[0]
    kind = 0
    ia = 0
    ib = 0
    if ax_i < nf:
        ux, uy, uz = normals[ax_i, 0], normals[ax_i, 1], normals[ax_i, 2]
        ia = ax_i
    elif ax_i < nf + 3:
        ia = ax_i - nf
        ux, uy, uz = R[0, ia], R[1, ia], R[2, ia]
        kind = 1
    else:
        j = ax_i - nf - 3
        ia = j // 3  # target edge
        ib = j % 3  # box axis
        ex = verts[edges[ia, 1], 0] - verts[edges[ia, 0], 0]
        ey = verts[edges[ia, 1], 1] - verts[edges[ia, 0], 1]
        ez = verts[edges[ia, 1], 2] - verts[edges[ia, 0], 2]
        bx, by, bz = R[0, ib], R[1, ib], R[2, ib]
        ux = ey * bz - ez * by
        uy = ez * bx - ex * bz
        uz = ex * by - ey * bx
        nn = np.sqrt(ux * ux + uy * uy + uz * uz)
        if nn <= 1e-10 * np.sqrt(ex * ex + ey * ey + ez * ez):
            return False, 2, ia, ib, 0.0, 0.0, 0.0, np.inf, np.inf  # parallel edges
        ux, uy, uz = ux / nn, uy / nn, uz / nn
        kind = 2
    tmax = -np.inf
    tmin = np.inf
    for v in range(verts.shape[0]):
        s = verts[v, 0] * ux + verts[v, 1] * uy + verts[v, 2] * uz
        tmax = max(tmax, s)
        tmin = min(tmin, s)
    bc = p[0] * ux + p[1] * uy + p[2] * uz
    br = (
        abs(half[0] * (R[0, 0] * ux + R[1, 0] * uy + R[2, 0] * uz))
        + abs(half[1] * (R[0, 1] * ux + R[1, 1] * uy + R[2, 1] * uz))
        + abs(half[2] * (R[0, 2] * ux + R[1, 2] * uy + R[2, 2] * uz))
    )
    return True, kind, ia, ib, ux, uy, uz, tmax - (bc - br), (bc + br) - tmin


@njit(cache=True)
def box_polytope_kernel(half, R, p, verts, normals, offsets, edges, tol):
    """Box (half extents, rotation R_TB, centre p_T) vs polytope. See ``box_vs_polyhedron``.

    Returns (sd, normal (3,), witness_box (3,), witness_target (3,)).
    """
    sd, n, wb, wt, _, _ = box_polytope_core(half, R, p, verts, normals, offsets, edges, tol, -1, 0)
    return sd, n, wb, wt


@njit(cache=True)
def box_polytope_persistent_kernel(half, R, p, verts, normals, offsets, edges, tol, axis_state):
    """``box_polytope_kernel`` with a persistent contact axis (SPEC §3.2, boxes).

    axis_state (2,) int64 [axis, sign], [-1, 0] when not in contact, updated in place. While
    the depth along the remembered axis is below the box's smallest half extent, the exact
    minimum-overlap axis is used and remembered (so a box can roll over an edge); deeper, the
    remembered axis — the one the contact entered by — is kept, so the normal cannot flip to
    the far side. Released when separated.
    """
    sd, n, wb, wt, ax, sg = box_polytope_core(
        half, R, p, verts, normals, offsets, edges, tol, axis_state[0], axis_state[1]
    )
    if sd >= 0.0:
        axis_state[0] = -1
        axis_state[1] = 0
    else:
        axis_state[0] = ax
        axis_state[1] = sg
    return sd, n, wb, wt


@njit(cache=True)
def box_polytope_core(half, R, p, verts, normals, offsets, edges, tol, keep_axis, keep_sign):
    """Box vs polytope; with keep_axis >= 0 and the overlap along (keep_axis, keep_sign) at
    least min(half), that overlap and axis are used instead of the minimum.
    Returns (sd, n, wb, wt, axis, sign), axis -1 if separated.
    """
    # Box vertices in T; vertex k = 4 ix + 2 iy + iz, an edge flips one bit.
    bv = np.empty((8, 3))
    for k in range(8):
        sx = 1.0 if k & 4 else -1.0
        sy = 1.0 if k & 2 else -1.0
        sz = 1.0 if k & 1 else -1.0
        for j in range(3):
            bv[k, j] = (
                p[j] + R[j, 0] * sx * half[0] + R[j, 1] * sy * half[1] + R[j, 2] * sz * half[2]
            )
    nv = verts.shape[0]
    nf = offsets.shape[0]
    ne = edges.shape[0]

    # --- Separating-axis test over all candidate axes; track the least overlap.
    best_ov = np.inf
    bnx = bny = bnz = 0.0
    best_kind = 0  # 0 target face, 1 box face, 2 edge-edge
    best_a = 0
    best_b = 0
    best_axis = -1
    best_sign = 0
    for ax_i in range(nf + 3 + 3 * ne):
        ok, kind, ia, ib, ux, uy, uz, ov_pos, ov_neg = _sat_axis(
            ax_i, half, R, p, verts, normals, edges
        )
        if not ok:
            continue
        if ov_pos <= ov_neg:
            ov = ov_pos
            sgn = 1.0
        else:
            ov = ov_neg
            sgn = -1.0
        if ov < best_ov:
            best_ov = ov
            bnx, bny, bnz = sgn * ux, sgn * uy, sgn * uz
            best_kind = kind
            best_a = ia
            best_b = ib
            best_axis = ax_i
            best_sign = 1 if sgn > 0.0 else -1
        if ov < 0.0:
            break  # separated: exact distance below

    if best_ov >= 0.0 and keep_axis >= 0:
        # deep along the axis the contact entered by: keep measuring along it (persistence)
        ok, kind, ia, ib, ux, uy, uz, ov_pos, ov_neg = _sat_axis(
            keep_axis, half, R, p, verts, normals, edges
        )
        ov = ov_pos if keep_sign > 0 else ov_neg
        if ok and ov >= min(half[0], min(half[1], half[2])):
            sgn = 1.0 if keep_sign > 0 else -1.0
            best_ov = ov
            bnx, bny, bnz = sgn * ux, sgn * uy, sgn * uz
            best_kind = kind
            best_a = ia
            best_b = ib
            best_axis = keep_axis
            best_sign = keep_sign

    n = np.empty(3)
    wb = np.empty(3)
    wt = np.empty(3)
    if best_ov >= 0.0:
        # Penetration (or touching): depth = best_ov along the best axis.
        depth = best_ov
        n[0], n[1], n[2] = bnx, bny, bnz
        if best_kind == 0:
            # deepest box vertex along -n; target witness on the face plane
            kmin = 0
            vmin = np.inf
            for k in range(8):
                s = bv[k, 0] * bnx + bv[k, 1] * bny + bv[k, 2] * bnz
                if s < vmin:
                    vmin = s
                    kmin = k
            for j in range(3):
                wb[j] = bv[kmin, j]
                wt[j] = wb[j] + depth * n[j]
        elif best_kind == 1:
            kmax = 0
            vmax = -np.inf
            for v in range(nv):
                s = verts[v, 0] * bnx + verts[v, 1] * bny + verts[v, 2] * bnz
                if s > vmax:
                    vmax = s
                    kmax = v
            for j in range(3):
                wt[j] = verts[kmax, j]
                wb[j] = wt[j] - depth * n[j]
        else:
            # supporting edges: the target edge parallel to edge best_a that is highest along
            # n, the box edge along axis best_b lowest along n; closest points of the two.
            a0, a1 = edges[best_a, 0], edges[best_a, 1]
            ax_ = verts[a1, 0] - verts[a0, 0]
            ay_ = verts[a1, 1] - verts[a0, 1]
            az_ = verts[a1, 2] - verts[a0, 2]
            ea2 = ax_ * ax_ + ay_ * ay_ + az_ * az_
            vmax = -np.inf
            ka = best_a
            for e in range(ne):
                e0, e1 = edges[e, 0], edges[e, 1]
                fx = verts[e1, 0] - verts[e0, 0]
                fy = verts[e1, 1] - verts[e0, 1]
                fz = verts[e1, 2] - verts[e0, 2]
                cx = fy * az_ - fz * ay_
                cy = fz * ax_ - fx * az_
                cz = fx * ay_ - fy * ax_
                if cx * cx + cy * cy + cz * cz <= 1e-20 * ea2 * (fx * fx + fy * fy + fz * fz):
                    s = (
                        (verts[e0, 0] + verts[e1, 0]) * bnx
                        + (verts[e0, 1] + verts[e1, 1]) * bny
                        + (verts[e0, 2] + verts[e1, 2]) * bnz
                    )
                    if s > vmax:
                        vmax = s
                        ka = e
            bit = 4 if best_b == 0 else (2 if best_b == 1 else 1)
            vmin = np.inf
            kb = 0
            for k in range(8):
                if k & bit == 0:
                    s = (
                        (bv[k, 0] + bv[k | bit, 0]) * bnx
                        + (bv[k, 1] + bv[k | bit, 1]) * bny
                        + (bv[k, 2] + bv[k | bit, 2]) * bnz
                    )
                    if s < vmin:
                        vmin = s
                        kb = k
            t0, t1 = edges[ka, 0], edges[ka, 1]
            s, _, _ = seg_closest_scalar(
                verts[t0, 0], verts[t0, 1], verts[t0, 2], verts[t1, 0], verts[t1, 1], verts[t1, 2],
                bv[kb, 0], bv[kb, 1], bv[kb, 2],
                bv[kb | bit, 0], bv[kb | bit, 1], bv[kb | bit, 2],
            )  # fmt: skip
            for j in range(3):
                wt[j] = verts[t0, j] + s * (verts[t1, j] - verts[t0, j])
                wb[j] = wt[j] - depth * n[j]
        return -depth, n, wb, wt, best_axis, best_sign

    # --- Separated: exact distance over feature pairs.
    best = np.inf
    for k in range(8):
        sd, nx, ny, nz, cx, cy, cz, _ = point_polytope_kernel(
            bv[k, 0], bv[k, 1], bv[k, 2], verts, normals, offsets, edges, tol
        )
        if sd < best:
            best = sd
            for j in range(3):
                wb[j] = bv[k, j]
            wt[0], wt[1], wt[2] = cx, cy, cz
            n[0], n[1], n[2] = nx, ny, nz
    for v in range(nv):
        # target vertex vs box: clamp in box coordinates
        dx, dy, dz = verts[v, 0] - p[0], verts[v, 1] - p[1], verts[v, 2] - p[2]
        d2 = 0.0
        c0 = c1 = c2 = 0.0
        for j in range(3):
            loc = R[0, j] * dx + R[1, j] * dy + R[2, j] * dz
            cl = min(max(loc, -half[j]), half[j])
            d2 += (loc - cl) ** 2
            if j == 0:
                c0 = cl
            elif j == 1:
                c1 = cl
            else:
                c2 = cl
        dist = np.sqrt(d2)
        if dist < best:
            best = dist
            for j in range(3):
                wt[j] = verts[v, j]
                wb[j] = p[j] + R[j, 0] * c0 + R[j, 1] * c1 + R[j, 2] * c2
            _unit_or_axis(wb, wt, dist, bnx, bny, bnz, n)
    for e in range(ne):
        t0, t1 = edges[e, 0], edges[e, 1]
        for k in range(8):
            for bit in (4, 2, 1):
                if k & bit:
                    continue
                kk = k | bit
                s, t, d2 = seg_closest_scalar(
                    verts[t0, 0], verts[t0, 1], verts[t0, 2],
                    verts[t1, 0], verts[t1, 1], verts[t1, 2],
                    bv[k, 0], bv[k, 1], bv[k, 2], bv[kk, 0], bv[kk, 1], bv[kk, 2],
                )  # fmt: skip
                if d2 < best * best:
                    dist = np.sqrt(d2)
                    best = dist
                    for j in range(3):
                        wt[j] = verts[t0, j] + s * (verts[t1, j] - verts[t0, j])
                        wb[j] = bv[k, j] + t * (bv[kk, j] - bv[k, j])
                    _unit_or_axis(wb, wt, dist, bnx, bny, bnz, n)
    # the separating axis's gap is a lower bound on the distance; it stands in when the
    # feature distance underflowed (coordinates so small that their squares vanish)
    return max(best, -best_ov), n, wb, wt, -1, 0


@njit(cache=True, inline="always")
def _unit_or_axis(wb, wt, dist, ax, ay, az, n):
    """n = (wb − wt) / dist; the separating axis (ax, ay, az) where dist underflowed to 0."""
    if dist > 0.0:
        for j in range(3):
            n[j] = (wb[j] - wt[j]) / dist
    else:
        n[0], n[1], n[2] = ax, ay, az


@njit(cache=True)
def box_may_touch_kernel(half, p, sphere_center, sphere_radius, reach):
    """Broad phase for a box: False when its bounding sphere (radius |half|) is farther than
    ``reach`` (m) from the target's bounding sphere — then the box is farther than ``reach``
    from the target and ``box_polytope_kernel`` (~µs) need not run."""
    dx, dy, dz = p[0] - sphere_center[0], p[1] - sphere_center[1], p[2] - sphere_center[2]
    rb = np.sqrt(half[0] ** 2 + half[1] ** 2 + half[2] ** 2)
    return dx * dx + dy * dy + dz * dz <= (sphere_radius + rb + reach) ** 2


def box_vs_polyhedron(
    half_extents: ArrayLike, R_TB: ArrayLike, p_T: ArrayLike, poly: Polyhedron
) -> tuple[float, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Exact signed distance between a box and the polyhedron (target frame T).

    half_extents (3,) m > 0; R_TB (3, 3) rotates box-frame vectors into T; p_T (3,) box centre.
    Returns ``(signed_distance_m, normal_T (3,), witness_box_T (3,), witness_target_T (3,))``:
    normal from target to box; ``witness_box - witness_target = signed_distance * normal``.
    In penetration the witnesses are a deepest point of one shape and its image moved by the
    depth along the normal (one point of the contact region, not its centroid).
    """
    h = np.ascontiguousarray(half_extents, dtype=np.float64)
    R = np.ascontiguousarray(R_TB, dtype=np.float64)
    p = np.ascontiguousarray(p_T, dtype=np.float64)
    if h.shape != (3,) or R.shape != (3, 3) or p.shape != (3,):
        raise ValueError(
            f"half_extents, R_TB, p_T: expected shapes (3,), (3, 3), (3,), got "
            f"{h.shape}, {R.shape}, {p.shape}"
        )
    err = _box_input_error(h, R, p)
    if err == 1:
        raise ValueError(f"half_extents: expected 3 finite positive lengths in m, got {h!r}")
    if err == 2:
        raise ValueError("R_TB: expected a finite proper rotation (R^T R = I to 1e-9, det R = +1)")
    if err == 3:
        raise ValueError(f"p_T: expected a finite (3,) position in m, got {p!r}")
    sd, n, wb, wt = box_polytope_kernel(
        h, R, p, poly.vertices, poly.normals, poly.offsets, poly.edges, INSIDE_TOL_REL * poly.scale
    )
    return float(sd), n, wb, wt


@njit(cache=True)
def _box_input_error(h, R, p):
    """0 if valid; 1 bad half extents, 2 not a finite proper rotation, 3 bad position."""
    for j in range(3):
        if not (np.isfinite(h[j]) and h[j] > 0.0):
            return 1
        if not np.isfinite(p[j]):
            return 3
    for i in range(3):
        for j in range(3):
            if not np.isfinite(R[i, j]):
                return 2
            d = R[0, i] * R[0, j] + R[1, i] * R[1, j] + R[2, i] * R[2, j] - (1.0 if i == j else 0.0)
            if abs(d) > 1e-9:
                return 2
    det = (
        R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1])
        - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
        + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0])
    )
    return 2 if det < 0.0 else 0


def _as_points(x: ArrayLike, name: str) -> NDArray[np.float64]:
    a = np.ascontiguousarray(x, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name}: expected an array of shape (N, 3) in m, got shape {a.shape}")
    if not _all_finite(a):
        raise ValueError(f"{name}: expected finite coordinates, found NaN or inf")
    return a


@njit(cache=True)
def _all_finite(a):
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not np.isfinite(a[i, j]):
                return False
    return True


def new_box_contact_state() -> NDArray[np.int64]:
    """Axis memory for one box: [axis, sign] = [-1, 0] (no contact)."""
    return np.array([-1, 0], dtype=np.int64)


def box_vs_polyhedron_persistent(
    half_extents: ArrayLike,
    R_TB: ArrayLike,
    p_T: ArrayLike,
    poly: Polyhedron,
    axis_state: NDArray[np.int64],
) -> tuple[float, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``box_vs_polyhedron`` with contact-axis persistence (``box_polytope_persistent_kernel``);
    ``axis_state`` from ``new_box_contact_state()`` is updated in place."""
    if axis_state.shape != (2,) or axis_state.dtype != np.int64:
        raise ValueError(
            f"axis_state: expected an int64 array of shape (2,), got {axis_state.dtype} "
            f"{axis_state.shape}"
        )
    box_vs_polyhedron(half_extents, R_TB, p_T, poly)  # validates the inputs
    h = np.ascontiguousarray(half_extents, dtype=np.float64)
    R = np.ascontiguousarray(R_TB, dtype=np.float64)
    p = np.ascontiguousarray(p_T, dtype=np.float64)
    sd, n, wb, wt = box_polytope_persistent_kernel(
        h, R, p, poly.vertices, poly.normals, poly.offsets, poly.edges,
        INSIDE_TOL_REL * poly.scale, axis_state,
    )  # fmt: skip
    return float(sd), n, wb, wt
