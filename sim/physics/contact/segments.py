"""Segment–segment closest points, for tether self-contact (capsules of the tether radius).

A tether segment is a capsule: the segment between two nodes swept by the tether radius r.
Two capsules touch when the distance between their axes is below 2 r.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray


@njit(cache=True)
def seg_closest_scalar(p0x, p0y, p0z, p1x, p1y, p1z, q0x, q0y, q0z, q1x, q1y, q1z):
    """Closest points of segments p0p1 and q0q1 (Ericson, Real-Time Collision Detection §5.1.9).

    Scalar coordinates in m. Returns (s, t, d2): the parameters in [0, 1] of the closest
    points p0 + s (p1 - p0) and q0 + t (q1 - q0), and their squared distance (m²).
    Parallel segments (a·e - b² <= 1e-14 a·e) take s = 0, which still gives a closest pair.
    """
    d1x, d1y, d1z = p1x - p0x, p1y - p0y, p1z - p0z
    d2x, d2y, d2z = q1x - q0x, q1y - q0y, q1z - q0z
    rx, ry, rz = p0x - q0x, p0y - q0y, p0z - q0z
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    eps = 1e-300
    if a <= eps and e <= eps:
        s = 0.0
        t = 0.0
    elif a <= eps:
        s = 0.0
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = d1x * rx + d1y * ry + d1z * rz
        if e <= eps:
            t = 0.0
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = d1x * d2x + d1y * d2y + d1z * d2z
            denom = a * e - b * b
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > 1e-14 * a * e else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t = 1.0
                s = min(max((b - c) / a, 0.0), 1.0)
    wx = rx + s * d1x - t * d2x
    wy = ry + s * d1y - t * d2y
    wz = rz + s * d1z - t * d2z
    return s, t, wx * wx + wy * wy + wz * wz


@njit(cache=True)
def seg_closest_kernel(p0, p1, q0, q1):
    """``seg_closest_scalar`` on (3,) arrays; returns (s, t, d2)."""
    return seg_closest_scalar(
        p0[0], p0[1], p0[2], p1[0], p1[1], p1[2], q0[0], q0[1], q0[2], q1[0], q1[1], q1[2]
    )


@njit(cache=True)
def segment_pairs_kernel(p0, p1, q0, q1, out_s, out_t, out_d):
    """Vectorised ``seg_closest_kernel`` over M pairs (rows of (M, 3) arrays); writes s, t, d."""
    for k in range(p0.shape[0]):
        s, t, d2 = seg_closest_kernel(p0[k], p1[k], q0[k], q1[k])
        out_s[k] = s
        out_t[k] = t
        out_d[k] = np.sqrt(d2)


def segment_vs_segment(
    p0: ArrayLike, p1: ArrayLike, q0: ArrayLike, q1: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray, NDArray]:
    """Closest points between M segment pairs p0p1 and q0q1, each (M, 3) in m.

    Returns ``(s (M,), t (M,), distance_m (M,), closest_p (M, 3), closest_q (M, 3))`` with
    ``closest_p = p0 + s (p1 - p0)`` and ``closest_q = q0 + t (q1 - q0)``.
    """
    arrs = []
    for name, x in (("p0", p0), ("p1", p1), ("q0", q0), ("q1", q1)):
        a = np.ascontiguousarray(x, dtype=np.float64)
        if a.ndim == 1:
            a = a[None, :]
        if a.ndim != 2 or a.shape[1] != 3 or not np.all(np.isfinite(a)):
            raise ValueError(f"{name}: expected finite points of shape (M, 3), got shape {a.shape}")
        arrs.append(a)
    m = arrs[0].shape[0]
    if any(a.shape[0] != m for a in arrs):
        raise ValueError(
            f"p0, p1, q0, q1: expected the same number of rows, got {[len(a) for a in arrs]}"
        )
    s, t, d = np.empty(m), np.empty(m), np.empty(m)
    segment_pairs_kernel(arrs[0], arrs[1], arrs[2], arrs[3], s, t, d)
    cp = arrs[0] + s[:, None] * (arrs[1] - arrs[0])
    cq = arrs[2] + t[:, None] * (arrs[3] - arrs[2])
    return s, t, d, cp, cq


@njit(cache=True)
def self_contact_candidates_kernel(positions, segments, reach, out_pairs):
    """Broad phase for tether self-contact: sweep-and-prune on x over segment AABBs.

    positions (N, 3) m; segments (S, 2) node indices; reach: AABBs are inflated by this (m,
    e.g. 2 × tether radius + margin). Segments sharing a node are never paired (they meet
    at that node by construction). Writes candidate pairs (i < j) to out_pairs[:count]
    (out_pairs must have room for S (S - 1) / 2 rows) and returns count.
    """
    ns = segments.shape[0]
    lo = np.empty((ns, 3))
    hi = np.empty((ns, 3))
    for k in range(ns):
        a = segments[k, 0]
        b = segments[k, 1]
        for j in range(3):
            lo[k, j] = min(positions[a, j], positions[b, j]) - 0.5 * reach
            hi[k, j] = max(positions[a, j], positions[b, j]) + 0.5 * reach
    order = np.argsort(lo[:, 0])
    count = 0
    for ii in range(ns):
        i = order[ii]
        for jj in range(ii + 1, ns):
            j = order[jj]
            if lo[j, 0] > hi[i, 0]:
                break
            if lo[j, 1] > hi[i, 1] or lo[i, 1] > hi[j, 1]:
                continue
            if lo[j, 2] > hi[i, 2] or lo[i, 2] > hi[j, 2]:
                continue
            si0, si1 = segments[i, 0], segments[i, 1]
            sj0, sj1 = segments[j, 0], segments[j, 1]
            if (si0 - sj0) * (si0 - sj1) * (si1 - sj0) * (si1 - sj1) == 0:  # share a node
                continue
            out_pairs[count, 0] = min(i, j)
            out_pairs[count, 1] = max(i, j)
            count += 1
    return count


def self_contact_candidates(
    positions: ArrayLike, segments: ArrayLike, reach_m: float
) -> NDArray[np.int64]:
    """Candidate segment pairs (K, 2), i < j, whose reach-inflated AABBs overlap.

    positions (N, 3) m; segments (S, 2) node indices. Pairs not returned are farther apart
    than ``reach_m`` (exact culling); adjacent segments (sharing a node) are excluded.
    """
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    seg = np.ascontiguousarray(segments, dtype=np.int64)
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise ValueError(f"positions: expected shape (N, 3), got {pos.shape}")
    if (
        seg.ndim != 2
        or seg.shape[1] != 2
        or (seg.size and (seg.min() < 0 or seg.max() >= len(pos)))
    ):
        raise ValueError(
            f"segments: expected (S, 2) node indices in [0, {len(pos)}), got {seg.shape}"
        )
    if not np.isfinite(reach_m) or reach_m < 0:
        raise ValueError(f"reach_m: expected a finite length >= 0, got {reach_m!r}")
    ns = seg.shape[0]
    out = np.empty((max(ns * (ns - 1) // 2, 1), 2), dtype=np.int64)
    k = self_contact_candidates_kernel(pos, seg, float(reach_m), out)
    return out[:k].copy()


@njit(cache=True)
def self_contact_forces_kernel(positions, velocities, segments, pairs, radius, prm, out_forces):
    """Hertz + damping contact between tether capsules (radius m), explicit; no friction.

    For each candidate pair (rows of ``pairs`` into ``segments``): closest points
    cp = p0 + s (p1 - p0), cq = q0 + t (q1 - q0), distance d, overlap delta = 2 r - d. If
    delta > 0, f = max(0, K delta^n + d_c delta_dot) along u = (cp - cq)/d, with delta_dot from
    the velocities interpolated at the closest points. +f u goes to the p segment's nodes with
    weights (1 - s, s), -f u to the q segment's with (1 - t, t). The forces sum to zero and,
    being along cp - cq, have zero total moment: momentum is conserved exactly.
    Adds into ``out_forces`` (N, 3) (the caller zeroes it); returns the number of contacts.
    """
    count = 0
    two_r = 2.0 * radius
    for k in range(pairs.shape[0]):
        a0, a1 = segments[pairs[k, 0], 0], segments[pairs[k, 0], 1]
        b0, b1 = segments[pairs[k, 1], 0], segments[pairs[k, 1], 1]
        s, t, d2 = seg_closest_scalar(
            positions[a0, 0], positions[a0, 1], positions[a0, 2],
            positions[a1, 0], positions[a1, 1], positions[a1, 2],
            positions[b0, 0], positions[b0, 1], positions[b0, 2],
            positions[b1, 0], positions[b1, 1], positions[b1, 2],
        )  # fmt: skip
        if d2 >= two_r * two_r or d2 <= 0.0:
            continue
        d = np.sqrt(d2)
        delta = two_r - d
        ddot = 0.0
        u = np.empty(3)
        for j in range(3):
            cp = positions[a0, j] + s * (positions[a1, j] - positions[a0, j])
            cq = positions[b0, j] + t * (positions[b1, j] - positions[b0, j])
            u[j] = (cp - cq) / d
            vp = (1.0 - s) * velocities[a0, j] + s * velocities[a1, j]
            vq = (1.0 - t) * velocities[b0, j] + t * velocities[b1, j]
            ddot -= (vp - vq) * u[j]
        f = prm.K * delta**prm.n + prm.d_c * ddot
        if f <= 0.0:
            continue
        count += 1
        for j in range(3):
            out_forces[a0, j] += (1.0 - s) * f * u[j]
            out_forces[a1, j] += s * f * u[j]
            out_forces[b0, j] -= (1.0 - t) * f * u[j]
            out_forces[b1, j] -= t * f * u[j]
    return count
