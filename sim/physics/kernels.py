"""Compiled (numba) kernels of the plant: forces, the tree solve, the three steppers.

Everything here takes plain float64/int64 arrays (see ``sim.physics.model`` for what each
array holds) and loops inside compiled code; ``run_steps`` advances many steps per call so
the Python interpreter is off the hot path. ``sim.physics.reference`` holds the numpy
reference implementations the tests compare against.

Point set (P = N + M): tether nodes 0..N-1 (hub = node 0) then the M module centres of
mass. ``parent[i] < i`` for every i ≥ 1 (a tree ordered root first), segment i joins
``parent[i]`` to point i — for a module point, to its attachment point ``x + R(q) a_B``.

Conventions: quaternions Hamilton, scalar last (x, y, z, w), ``q`` rotates body vectors
into I. Body angular momentum ``L`` is kept in I about the body's own centre of mass and
includes the wheels: ``ω_B = I⁻¹ (Rᵀ L - h_B)``. Target contact geometry is evaluated in
the target frame T.

Status codes returned by ``run_steps`` (guards, see ``sim.physics.guards``):
0 ok, 1 non-finite state, 2 strain above the break strain, 3 penetration above bound.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sim.physics import _numba_cache
from sim.physics import scratch as S  # noqa: N812 (the scratch rows' names)
from sim.physics.contact.box_features import target_features_in_box
from sim.physics.contact.forces import friction_mu_kernel
from sim.physics.contact.forces import slip_speed_solve_saturated as slip_speed_solve
from sim.physics.contact.queries import point_polytope_kernel

_numba_cache.refresh()

# self-contact broad phase: candidate pairs are rebuilt once a node moved more than half
# this margin (m) since the last build, so the culling stays exact in between
SELF_MARGIN = 0.01
# methods
SYMPLECTIC_EULER, IMPLICIT_EULER, RK4 = 0, 1, 2
# fast-math flags that keep NaN/inf semantics (the guards must still see them)
FAST = {"reassoc", "contract", "arcp"}
# target kinds
TARGET_NONE, TARGET_KINEMATIC, TARGET_DYNAMIC = 0, 1, 2
# faces a contact that entered along n_e may push out through: n_f·n_e ≥ this (−0.5: within
# 120° of the entry normal — a cube's adjacent faces (0) are in, the far side (−1) is out)
ENTRY_SIDE_COS = -0.5


@njit(cache=True, inline="always")
def quat_to_R(q, R):
    """R (3, 3) from q (x, y, z, w), written into ``R``."""
    x, y, z, w = q[0], q[1], q[2], q[3]
    R[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    R[0, 1] = 2.0 * (x * y - z * w)
    R[0, 2] = 2.0 * (x * z + y * w)
    R[1, 0] = 2.0 * (x * y + z * w)
    R[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    R[1, 2] = 2.0 * (y * z - x * w)
    R[2, 0] = 2.0 * (x * z - y * w)
    R[2, 1] = 2.0 * (y * z + x * w)
    R[2, 2] = 1.0 - 2.0 * (x * x + y * y)


@njit(cache=True)
def quat_integrate(q, w_B, h):
    """q ← q ⊗ exp(w_B h / 2) (body-rate exponential map), renormalised. In place."""
    wx, wy, wz = w_B[0] * h, w_B[1] * h, w_B[2] * h
    th = math.sqrt(wx * wx + wy * wy + wz * wz)
    if th < 1e-300:
        return
    if th < 1e-3:
        # series of sin(θ/2)/θ and cos(θ/2): next terms θ⁶/322560 and θ⁶/46080 relative
        # (< 3e-23 here), exact to double precision without sin/cos calls
        t2 = th * th
        s = 0.5 - t2 * (1.0 / 48.0) + t2 * t2 * (1.0 / 3840.0)
        cw = 1.0 - t2 * 0.125 + t2 * t2 * (1.0 / 384.0)
    else:
        s = math.sin(0.5 * th) / th
        cw = math.cos(0.5 * th)
    rx, ry, rz, rw = wx * s, wy * s, wz * s, cw
    px, py, pz, pw = q[0], q[1], q[2], q[3]
    q[0] = pw * rx + rw * px + (py * rz - pz * ry)
    q[1] = pw * ry + rw * py + (pz * rx - px * rz)
    q[2] = pw * rz + rw * pz + (px * ry - py * rx)
    q[3] = pw * rw - (px * rx + py * ry + pz * rz)
    n = math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    for a in range(4):
        q[a] /= n


@njit(cache=True, inline="always")
def body_rates(q, L, h, inertia, R, w_B, w_I):
    """ω_B = I⁻¹ (Rᵀ L − h) and ω_I = R ω_B for one body; R filled from q."""
    quat_to_R(q, R)
    for a in range(3):
        la = R[0, a] * L[0] + R[1, a] * L[1] + R[2, a] * L[2]
        w_B[a] = (la - h[a]) / inertia[a]
    for a in range(3):
        w_I[a] = R[a, 0] * w_B[0] + R[a, 1] * w_B[1] + R[a, 2] * w_B[2]


@njit(cache=True)
def point_query(px, py, pz, normals, offsets, verts, edges, tol):
    """Exact signed distance of a point to the convex polytope and the unit normal from
    the polytope toward the point (``sim.physics.contact.queries.point_polytope_kernel``).

    Returns (sd, nx, ny, nz): sd < 0 inside (−depth, least-depth face normal).
    """
    sd, nx, ny, nz, _, _, _, _ = point_polytope_kernel(
        px, py, pz, verts, normals, offsets, edges, tol
    )
    return sd, nx, ny, nz


@njit(cache=True, inline="always")
def box_bounds(verts, normals, lo, hi):
    """lo, hi (3,) ← the vertices' bounding box (T frame). True when the polytope is that
    axis-aligned box itself (8 vertices on its corners, 6 axis-aligned face normals), the
    case ``point_query_fast`` answers in closed form."""
    for a in range(3):
        lo[a] = np.inf
        hi[a] = -np.inf
        for j in range(verts.shape[0]):
            lo[a] = min(lo[a], verts[j, a])
            hi[a] = max(hi[a], verts[j, a])
    if verts.shape[0] != 8 or normals.shape[0] != 6:
        return False
    for j in range(8):
        for a in range(3):
            if verts[j, a] != lo[a] and verts[j, a] != hi[a]:
                return False
    for f in range(6):
        nz = 0
        for a in range(3):
            if normals[f, a] != 0.0:
                nz += 1
                if abs(normals[f, a]) != 1.0:
                    return False
        if nz != 1:
            return False
    return True


@njit(cache=True, inline="always")
def point_query_fast(px, py, pz, normals, offsets, verts, edges, tol, is_box, lo, hi):
    """``point_query`` with a closed form for an axis-aligned box target (``box_bounds``):
    outside, the closest boundary point is the clamp of p to [lo, hi] (exact: the same
    point as the polytope kernel's face/edge search); inside, the least-depth face (the
    polytope kernel's answer, up to the order in which exact ties are broken)."""
    if not is_box:
        return point_query(px, py, pz, normals, offsets, verts, edges, tol)
    dx = px - min(max(px, lo[0]), hi[0])
    dy = py - min(max(py, lo[1]), hi[1])
    dz = pz - min(max(pz, lo[2]), hi[2])
    d2 = dx * dx + dy * dy + dz * dz
    if d2 > 0.0:
        dist = math.sqrt(d2)
        inv = 1.0 / dist
        return dist, dx * inv, dy * inv, dz * inv
    # inside (or on the boundary): the face of least depth (ties: −x, +x, −y, … first)
    best = px - lo[0]
    ax = 0
    sg = -1.0
    for a in range(3):
        p_a = px if a == 0 else (py if a == 1 else pz)
        d_lo = p_a - lo[a]
        d_hi = hi[a] - p_a
        if d_lo < best:
            best, ax, sg = d_lo, a, -1.0
        if d_hi < best:
            best, ax, sg = d_hi, a, 1.0
    return -best, sg if ax == 0 else 0.0, sg if ax == 1 else 0.0, sg if ax == 2 else 0.0


@njit(cache=True, inline="always")
def entry_side_depth(p0, p1, p2, radius, normals, offsets, ex, ey, ez):
    """(δ, n) of a centre inside the polytope: r + the least depth below the faces on the
    entry side (``n_f·n_e ≥ ENTRY_SIDE_COS``) and that face's outward normal (T)."""
    best = np.inf
    bx, by, bz = ex, ey, ez
    for f in range(normals.shape[0]):
        nx, ny, nz = normals[f, 0], normals[f, 1], normals[f, 2]
        if nx * ex + ny * ey + nz * ez < ENTRY_SIDE_COS:
            continue
        depth = offsets[f] - (nx * p0 + ny * p1 + nz * p2)
        if depth < best:
            best, bx, by, bz = depth, nx, ny, nz
    return radius + best, bx, by, bz


@njit(cache=True, inline="always")
def contact_depth(
    p0, p1, p2, radius, normals, offsets, verts, edges, tol, n_e, in_c, i, update, is_box, lo, hi
):
    """Penetration depth and normal (T frame) of sphere ``i`` (centre (p0, p1, p2), radius
    ``radius`` m) with a persistent entry normal: its memory is row ``n_e[i]`` (3,) and
    flag ``in_c[i]`` (addressed by index: no array views on the hot path). ``is_box``,
    ``lo``, ``hi``: the closed forms of ``point_query_fast``.

    Rule (keeps the normal consistent through a contact, SPEC.md §3.2): while the centre
    is outside the polytope the exact closest-feature normal is used and remembered in
    ``n_e``; once the centre is inside, the depth is that below the least-deep face on the
    entry side, ``δ = r + min_f (h_f − n_f·p)`` over the faces with ``n_f·n_e ≥
    ENTRY_SIDE_COS``, along that face's normal, until the centre is outside again — so a
    deep node is pushed back out the way it came, never through the far side. A minimum
    over a fixed set of planes is continuous and equals r where the centre leaves through
    any of them, so δ is continuous in p through the whole contact and the Hertz force
    derives from the potential K δ^{n+1}/(n+1): elastic contact conserves energy. (A depth
    measured along the entry normal alone does not: a node pressed into an edge that
    slides round it onto the next face keeps a depth along the old normal far larger
    than its real one, and that surplus energy vanishes when it leaves.)
    Returns (δ, nx, ny, nz); δ ≤ 0 is no contact. ``update``: write ``n_e``/``in_c``.
    """
    sd, nx, ny, nz = point_query_fast(
        p0, p1, p2, normals, offsets, verts, edges, tol, is_box, lo, hi
    )
    if sd > 0.0:
        if update:
            n_e[i, 0], n_e[i, 1], n_e[i, 2] = nx, ny, nz
            in_c[i] = 1 if sd < radius else 0
        return radius - sd, nx, ny, nz
    if in_c[i] == 0 and update:
        # centre inside with no remembered normal (started inside): take the exact one
        n_e[i, 0], n_e[i, 1], n_e[i, 2] = nx, ny, nz
    if in_c[i] == 0 and not update:
        return radius - sd, nx, ny, nz
    if update:
        in_c[i] = 1
    return entry_side_depth(p0, p1, p2, radius, normals, offsets, n_e[i, 0], n_e[i, 1], n_e[i, 2])


@njit(cache=True, inline="always")
def hertz_pow(delta, expo):
    """δ^n, with n = 3/2 (Hertz) as δ √δ (no pow call)."""
    if expo == 1.5:
        return delta * math.sqrt(delta)
    return delta**expo


@njit(cache=True, inline="always")
def segment_tension(
    i, cx, cy, cz, ux, uy, uz, px, py, pz, wx, wy, wz, l0, k, d, el, damp, smax, imax
):  # fmt: skip
    """Pull-only Kelvin–Voigt force of segment i (SPEC §3.1), scalars in and out.

    The segment runs from its parent point p (position p·, velocity w·) to its end c
    (position c·, velocity u·: the point itself, or a module's attachment point); rest
    length l0 (m), stiffness k (N/m), damping d (N·s/m); ``el``/``damp``: the elastic and
    damping terms are on. T = k (l − l0) + d l̇ while l > l0, applied only if T > 0 (a rope
    cannot push; the damping term alone may not make it push). Also keeps the running
    strain maximum (smax, at segment imax).

    The one copy of this arithmetic, inlined (numba IR, scalars only: no array traffic or
    reference counting across the call) into ``compute_forces`` and the fused tether-only
    pass ``sim.physics.steppers._tether_se_pass``.
    Returns (rx, ry, rz, l, pull, fx, fy, fz, smax, imax): r = c − p (m), l = |r|, and when
    ``pull`` the force T ŝ (N) that acts on p (−T ŝ on the end).
    """
    rx, ry, rz = cx - px, cy - py, cz - pz
    ln = math.sqrt(rx * rx + ry * ry + rz * rz)
    ext = ln - l0
    if ext > smax * l0:  # strain ext / l0 above the maximum: divide only then
        strain = ext / l0
        if strain > smax:
            smax = strain
            imax = i
    pull = False
    fx = fy = fz = 0.0
    if ext > 0.0 and el:
        inv = 1.0 / ln
        sx, sy, sz = rx * inv, ry * inv, rz * inv
        T = k * ext
        if damp:
            T += d * ((ux - wx) * sx + (uy - wy) * sy + (uz - wz) * sz)
        if T > 0.0:
            pull = True
            fx, fy, fz = T * sx, T * sy, T * sz
    return rx, ry, rz, ln, pull, fx, fy, fz, smax, imax


@njit(cache=True, inline="always")
def module_attachment(b, N, x, v, q, L, hw, inertia_B, attach_B, R, w_B, w_I, A, vA, a_I):
    """Module b's tether attachment: lever a_I[b] = R attach_B[b], point A[b] and its
    velocity vA[b] (I). Leaves R, w_B, w_I holding module b's rotation and rates."""
    body_rates(q[b], L[b], hw[b], inertia_B[b], R, w_B, w_I)
    for a in range(3):
        a_I[b, a] = R[a, 0] * attach_B[b, 0] + R[a, 1] * attach_B[b, 1] + R[a, 2] * attach_B[b, 2]
    A[b, 0] = x[N + b, 0] + a_I[b, 0]
    A[b, 1] = x[N + b, 1] + a_I[b, 1]
    A[b, 2] = x[N + b, 2] + a_I[b, 2]
    vA[b, 0] = v[N + b, 0] + w_I[1] * a_I[b, 2] - w_I[2] * a_I[b, 1]
    vA[b, 1] = v[N + b, 1] + w_I[2] * a_I[b, 0] - w_I[0] * a_I[b, 2]
    vA[b, 2] = v[N + b, 2] + w_I[0] * a_I[b, 1] - w_I[1] * a_I[b, 0]


@njit(cache=True, inline="always")
def module_thrust(b, N, R, thrust_B, torque_B, F, tau):
    """Module b's thruster force and torque (body frame inputs, rotated by R = R_IB) into
    F[N + b] and tau[b]."""
    for a in range(3):
        F[N + b, a] += (
            R[a, 0] * thrust_B[b, 0] + R[a, 1] * thrust_B[b, 1] + R[a, 2] * thrust_B[b, 2]
        )
        tau[b, a] += R[a, 0] * torque_B[b, 0] + R[a, 1] * torque_B[b, 1] + R[a, 2] * torque_B[b, 2]


@njit(cache=True, fastmath=FAST)
def compute_forces(
    x, v, q, L, hw, tr, tv, tq, tL,
    mass, parent, l0, kk, dd, point_body, attach_B, inertia_B, thrust_B, torque_B,
    drag_factor, air_v, node_radius, tkind, t_inertia, normals, offsets, verts, edges, tol,
    bradius, box_B, cparams, flags, n_e, in_c, n_em, in_cm, latch, ccache,
    explicit_contact_damping, update,
    F, tau, FT, tauT, stats, W, WM,
):  # fmt: skip
    """Forces on the points F (P, 3), torques on modules tau (M, 3) about their centres,
    force and torque on the target (FT, tauT), all in I, at the given state.

    Contact: Hertz elastic part always; damping (clamped f_N ≥ 0) and Anderson friction
    only with ``explicit_contact_damping`` (RK4), else left to ``contact_implicit``.
    ``stats``: [max strain, argmax segment, max penetration, argmax point, status point].
    Returns a status code (0 ok, 2 strain above break, 3 penetration above bound).
    """
    P = x.shape[0]
    M = q.shape[0]
    N = P - M
    F[:] = 0.0
    tau[:] = 0.0
    FT[:] = 0.0
    tauT[:] = 0.0
    status = 0
    R = W[S.FORCES_R : S.FORCES_R + 3]
    w_B = W[S.FORCES_W_B]
    w_I = W[S.FORCES_W_I]
    A = WM[S.WM_ATTACH]  # attachment points, I
    vA = WM[S.WM_ATTACH_V]
    a_I = WM[S.WM_LEVER]
    for b in range(M):
        module_attachment(b, N, x, v, q, L, hw, inertia_B, attach_B, R, w_B, w_I, A, vA, a_I)
        if flags.thrust:
            module_thrust(b, N, R, thrust_B, torque_B, F, tau)
    # --- tether: pull-only Kelvin–Voigt segments (SPEC.md §3.1) and drag (§3.4)
    use_damp = flags.damping
    use_drag = flags.drag
    use_el = flags.elastic
    smax = stats[0]  # running maximum strain in registers (stats may alias nothing, but
    imax = stats[1]  # the compiler cannot know: one store after the loop)
    for i in range(1, P):
        p = parent[i]
        b = point_body[i]
        if b >= 0:
            cx, cy, cz = A[b, 0], A[b, 1], A[b, 2]
            ux, uy, uz = vA[b, 0], vA[b, 1], vA[b, 2]
        else:
            cx, cy, cz = x[i, 0], x[i, 1], x[i, 2]
            ux, uy, uz = v[i, 0], v[i, 1], v[i, 2]
        rx, ry, rz, ln, pull, fx, fy, fz, smax, imax = segment_tension(
            i, cx, cy, cz, ux, uy, uz, x[p, 0], x[p, 1], x[p, 2], v[p, 0], v[p, 1], v[p, 2],
            l0[i], kk[i], dd[i], use_el, use_damp, smax, imax,
        )  # fmt: skip
        if pull:
            F[p, 0] += fx
            F[p, 1] += fy
            F[p, 2] += fz
            F[i, 0] -= fx
            F[i, 1] -= fy
            F[i, 2] -= fz
            if b >= 0:
                tau[b, 0] -= a_I[b, 1] * fz - a_I[b, 2] * fy
                tau[b, 1] -= a_I[b, 2] * fx - a_I[b, 0] * fz
                tau[b, 2] -= a_I[b, 0] * fy - a_I[b, 1] * fx
        if use_drag and ln > 0.0:
            # node p and (if a node) i each carry the half-segment next to them
            for end in range(2):
                j = p if end == 0 else i
                if end == 1 and b >= 0:
                    continue
                wx, wy, wz = v[j, 0] - air_v[0], v[j, 1] - air_v[1], v[j, 2] - air_v[2]
                sp = math.sqrt(wx * wx + wy * wy + wz * wz)
                # n = (w × r) × r = r (w·r) − w |r|²  (= −|r|² w_⊥: opposes the motion)
                wr = wx * rx + wy * ry + wz * rz
                c = drag_factor * sp / ln
                F[j, 0] += c * (rx * wr - wx * ln * ln)
                F[j, 1] += c * (ry * wr - wy * ln * ln)
                F[j, 2] += c * (rz * wr - wz * ln * ln)
    stats[0] = smax
    stats[1] = imax
    if strain_guard(stats):
        status = 2
    # --- contact with the target (SPEC.md §3.2, §3.3)
    if tkind != TARGET_NONE and (flags.contact or flags.module_contact):
        RT = W[S.TARGET_R : S.TARGET_R + 3]
        quat_to_R(tq, RT)
        wT_B = W[S.TARGET_W_B]
        wT_I = W[S.TARGET_W_I]
        W[S.TARGET_H0, :] = 0.0
        body_rates(tq, tL, W[S.TARGET_H0], t_inertia, RT, wT_B, wT_I)
        pT = W[S.TARGET_P]
        st = contact_points(
            x, v, N, M, tr, tv, RT, wT_I, node_radius, normals, offsets, verts, edges, tol, bradius,
            box_B, q, L, hw, inertia_B, cparams, flags, n_e, in_c, n_em, in_cm, latch, ccache,
            explicit_contact_damping, update, F, tau, FT, tauT, stats, pT, W,
        )  # fmt: skip
        if st != 0:
            status = st
    return status


@njit(cache=True)
def strain_guard(stats):
    return stats[0] > stats[5]


@njit(cache=True, inline="always")
def _contact_force(cx, cy, cz, ux, uy, uz, delta, nx, ny, nz, K, dc, cparams, flags, damped):
    """Contact force (fx, fy, fz) (I) on the body at world point c with relative velocity
    u: Hertz elastic part, plus (``damped``) clamped damping and Anderson friction. Scalars
    out (no array traffic: the callers' sums stay in registers)."""
    fn = K * hertz_pow(delta, cparams.exponent)
    un = ux * nx + uy * ny + uz * nz
    if damped:
        fn = max(fn - dc * un, 0.0)
    fx = fn * nx
    fy = fn * ny
    fz = fn * nz
    if damped and flags.friction:
        tx, ty, tz = ux - un * nx, uy - un * ny, uz - un * nz
        s = math.sqrt(tx * tx + ty * ty + tz * tz)
        if s > 0.0:
            phi = friction_mu_kernel(
                s,
                cparams.mu_static,
                cparams.mu_dynamic,
                cparams.stribeck_speed,
                cparams.stribeck_exponent,
                cparams.tanh_gain,
            )
            fx -= fn * phi * tx / s
            fy -= fn * phi * ty / s
            fz -= fn * phi * tz / s
    return fx, fy, fz


@njit(cache=True, fastmath=FAST)
def contact_points(
    x, v, N, M, tr, tv, RT, wT_I, radius, normals, offsets, verts, edges, tol, bradius, box_B,
    q, L, hw, inertia_B, cparams, flags, n_e, in_c, n_em, in_cm, latch, ccache, damped, update,
    F, tau, FT, tauT, stats, pT, W,
):  # fmt: skip
    """Node spheres, module box corners and the target features inside module boxes
    (``_module_feature_forces``) against the target; forces into F/tau/FT/tauT.

    Broad phase: a point farther than the target's bounding sphere (plus its radius and
    the module half-diagonal) from the target centre skips the narrow phase.
    The reaction on the target acts at the node centre / the module corner, so linear and
    angular momentum of the whole system are conserved exactly by the force pair.
    """
    status = 0
    ccache[:, 0] = 0.0
    f = W[S.CONTACT_F]
    lo = W[S.CONTACT_LO]
    hi = W[S.CONTACT_HI]
    is_box = box_bounds(verts, normals, lo, hi)
    ft0 = ft1 = ft2 = tt0 = tt1 = tt2 = 0.0  # the nodes' reaction on the target
    # loop invariants in registers (stores to F, ccache, n_e may alias any array argument)
    t0, t1, t2 = tr[0], tr[1], tr[2]
    r00, r01, r02 = RT[0, 0], RT[0, 1], RT[0, 2]
    r10, r11, r12 = RT[1, 0], RT[1, 1], RT[1, 2]
    r20, r21, r22 = RT[2, 0], RT[2, 1], RT[2, 2]
    lo0, lo1, lo2 = lo[0] - radius, lo[1] - radius, lo[2] - radius
    hi0, hi1, hi2 = hi[0] + radius, hi[1] + radius, hi[2] + radius
    reach2 = (bradius + radius) ** 2
    for i in range(N):
        if not flags.contact:
            break
        dx, dy, dz = x[i, 0] - t0, x[i, 1] - t1, x[i, 2] - t2
        if dx * dx + dy * dy + dz * dz > reach2:
            if update:
                in_c[i] = 0
            continue
        p0 = r00 * dx + r10 * dy + r20 * dz
        p1 = r01 * dx + r11 * dy + r21 * dz
        p2 = r02 * dx + r12 * dy + r22 * dz
        if p0 < lo0 or p0 > hi0 or p1 < lo1 or p1 > hi1 or p2 < lo2 or p2 > hi2:
            # outside the target's bounding box grown by the radius: no contact
            if update:
                in_c[i] = 0
            continue
        delta, nx, ny, nz = contact_depth(
            p0, p1, p2, radius, normals, offsets, verts, edges, tol, n_e, in_c, i, update, is_box,
            lo, hi,
        )  # fmt: skip
        if delta <= 0.0:
            continue
        if delta > stats[2]:
            stats[2] = delta
            stats[3] = i
            if delta > cparams.max_penetration:
                status = 3
                stats[4] = i
        mx = r00 * nx + r01 * ny + r02 * nz
        my = r10 * nx + r11 * ny + r12 * nz
        mz = r20 * nx + r21 * ny + r22 * nz
        ccache[i, 0], ccache[i, 1], ccache[i, 2], ccache[i, 3] = delta, mx, my, mz
        ux = v[i, 0] - (tv[0] + wT_I[1] * dz - wT_I[2] * dy)
        uy = v[i, 1] - (tv[1] + wT_I[2] * dx - wT_I[0] * dz)
        uz = v[i, 2] - (tv[2] + wT_I[0] * dy - wT_I[1] * dx)
        f0, f1, f2 = _contact_force(
            x[i, 0], x[i, 1], x[i, 2], ux, uy, uz, delta, mx, my, mz,
            cparams.node_stiffness, cparams.node_damping, cparams, flags, damped,
        )  # fmt: skip
        F[i, 0] += f0
        F[i, 1] += f1
        F[i, 2] += f2
        ft0 -= f0
        ft1 -= f1
        ft2 -= f2
        tt0 -= dy * f2 - dz * f1
        tt1 -= dz * f0 - dx * f2
        tt2 -= dx * f1 - dy * f0
    FT[0] += ft0
    FT[1] += ft1
    FT[2] += ft2
    tauT[0] += tt0
    tauT[1] += tt1
    tauT[2] += tt2
    if flags.module_contact:
        R = W[S.CMOD_R : S.CMOD_R + 3]
        w_B = W[S.CMOD_W_B]
        w_I = W[S.CMOD_W_I]
        half_diag = 0.0
        for j in range(box_B.shape[0]):
            half_diag = max(
                half_diag, math.sqrt(box_B[j, 0] ** 2 + box_B[j, 1] ** 2 + box_B[j, 2] ** 2)
            )
        for b in range(M):
            i = N + b
            dx0, dy0, dz0 = x[i, 0] - tr[0], x[i, 1] - tr[1], x[i, 2] - tr[2]
            if dx0 * dx0 + dy0 * dy0 + dz0 * dz0 > (bradius + half_diag) ** 2:
                if update:
                    in_cm[b, :] = 0
                continue
            body_rates(q[b], L[b], hw[b], inertia_B[b], R, w_B, w_I)
            for j in range(box_B.shape[0]):
                ox = R[0, 0] * box_B[j, 0] + R[0, 1] * box_B[j, 1] + R[0, 2] * box_B[j, 2]
                oy = R[1, 0] * box_B[j, 0] + R[1, 1] * box_B[j, 1] + R[1, 2] * box_B[j, 2]
                oz = R[2, 0] * box_B[j, 0] + R[2, 1] * box_B[j, 1] + R[2, 2] * box_B[j, 2]
                dx, dy, dz = dx0 + ox, dy0 + oy, dz0 + oz
                far = False
                for a in range(3):
                    pT[a] = RT[0, a] * dx + RT[1, a] * dy + RT[2, a] * dz
                    if pT[a] < lo[a] or pT[a] > hi[a]:
                        far = True
                if far:
                    if update:
                        in_cm[b, j] = 0
                    continue
                delta, nx, ny, nz = contact_depth(
                    pT[0], pT[1], pT[2], 0.0, normals, offsets, verts, edges, tol, n_em[b],
                    in_cm[b], j, update, is_box, lo, hi,
                )  # fmt: skip
                if delta <= 0.0:
                    continue
                if delta > stats[2]:
                    stats[2] = delta
                    stats[3] = i
                    if delta > cparams.max_penetration:
                        status = 3
                        stats[4] = i
                mx = RT[0, 0] * nx + RT[0, 1] * ny + RT[0, 2] * nz
                my = RT[1, 0] * nx + RT[1, 1] * ny + RT[1, 2] * nz
                mz = RT[2, 0] * nx + RT[2, 1] * ny + RT[2, 2] * nz
                row = N + 8 * b + j
                ccache[row, 0], ccache[row, 1], ccache[row, 2], ccache[row, 3] = delta, mx, my, mz
                approach = _module_point_force(
                    i, b, ox, oy, oz, dx, dy, dz, delta, mx, my, mz, v, tv, w_I, wT_I, cparams,
                    flags, damped, F, tau, FT, tauT, f,
                )  # fmt: skip
                # micro-spine grippers engage on a corner contact approached slower than
                # the gripper's limit: bond that corner to the target point under it
                if (
                    update
                    and flags.grip
                    and latch[b, 0] == 0.0
                    and approach <= cparams.grip_max_speed
                ):
                    latch[b, 0] = 1.0
                    for a in range(3):
                        latch[b, 1 + a] = box_B[j, a]
                        latch[b, 4 + a] = pT[a]
            status = max(
                status,
                _module_feature_forces(
                    x, v, N, M, b, tr, tv, RT, wT_I, verts, edges, box_B, cparams, flags,
                    ccache, damped, F, tau, FT, tauT, stats, R, w_I, f, W,
                ),
            )  # fmt: skip
    if flags.grip:
        grip_bonds(x, v, N, M, tr, tv, RT, wT_I, q, L, hw, inertia_B, cparams, latch, F, tau, FT,
                   tauT, W)  # fmt: skip
    return status


@njit(cache=True, inline="always")
def _module_point_force(
    i, b, ox, oy, oz, dx, dy, dz, delta, mx, my, mz, v, tv, w_I, wT_I, cparams, flags, damped,
    F, tau, FT, tauT, f,
):  # fmt: skip
    """Module contact at one point: lever o (I) from the module centre, d (I) from the
    target centre, depth and normal m (I). The force (Hertz + damping + friction) on
    module b at that point into F / tau, its reaction on the target into FT / tauT (same
    point: momentum conserved). Returns the approach speed −u·m (m/s)."""
    # the point's velocity relative to the target's material point there
    ux = v[i, 0] + w_I[1] * oz - w_I[2] * oy - (tv[0] + wT_I[1] * dz - wT_I[2] * dy)
    uy = v[i, 1] + w_I[2] * ox - w_I[0] * oz - (tv[1] + wT_I[2] * dx - wT_I[0] * dz)
    uz = v[i, 2] + w_I[0] * oy - w_I[1] * ox - (tv[2] + wT_I[0] * dy - wT_I[1] * dx)
    f[0], f[1], f[2] = _contact_force(
        dx, dy, dz, ux, uy, uz, delta, mx, my, mz,
        cparams.module_stiffness, cparams.module_damping, cparams, flags, damped,
    )  # fmt: skip
    for a in range(3):
        F[i, a] += f[a]
        FT[a] -= f[a]
    tau[b, 0] += oy * f[2] - oz * f[1]
    tau[b, 1] += oz * f[0] - ox * f[2]
    tau[b, 2] += ox * f[1] - oy * f[0]
    tauT[0] -= dy * f[2] - dz * f[1]
    tauT[1] -= dz * f[0] - dx * f[2]
    tauT[2] -= dx * f[1] - dy * f[0]
    return -(ux * mx + uy * my + uz * mz)


@njit(cache=True, inline="always")
def feature_rows(N, M, b, verts, edges):
    """First ccache row and row count of module b's target-feature contacts (``ccache`` is
    (N + 8M + M (V + 2E), 7): nodes, module corners, then these)."""
    nf = verts.shape[0] + 2 * edges.shape[0]
    return N + 8 * M + nf * b, nf


@njit(cache=True, inline="always")
def module_features_T(x, N, b, tr, RT, R, box_B, verts, edges, out, W):
    """Target vertices / edges inside module b's box (``box_features``), rows
    [point_T (3), depth, n_T (3)] into ``out``; returns the count. R: the module's R_IB."""
    R_TB = W[S.FEAT_R_TB : S.FEAT_R_TB + 3]
    c_T = W[S.FEAT_C_T]
    half = W[S.FEAT_HALF]
    for a in range(3):
        half[a] = 0.0
        for j in range(box_B.shape[0]):
            half[a] = max(half[a], abs(box_B[j, a]))
        c_T[a] = (
            RT[0, a] * (x[N + b, 0] - tr[0])
            + RT[1, a] * (x[N + b, 1] - tr[1])
            + RT[2, a] * (x[N + b, 2] - tr[2])
        )
        for k in range(3):
            R_TB[a, k] = RT[0, a] * R[0, k] + RT[1, a] * R[1, k] + RT[2, a] * R[2, k]
    return target_features_in_box(half, R_TB, c_T, verts, edges, out)


@njit(cache=True)
def _module_feature_forces(
    x, v, N, M, b, tr, tv, RT, wT_I, verts, edges, box_B, cparams, flags, ccache, damped,
    F, tau, FT, tauT, stats, R, w_I, f, W,
):  # fmt: skip
    """Hertz (+ damping, friction) forces of module b's target-feature contacts, the
    reaction on the target at the same points; each row of ``ccache`` rewritten in place
    to [depth, normal I (3), lever from the module centre I (3)] for the implicit pass.
    Returns the guard status (3: deeper than the physical bound)."""
    r0, nf = feature_rows(N, M, b, verts, edges)
    rows = ccache[r0 : r0 + nf]
    count = module_features_T(x, N, b, tr, RT, R, box_B, verts, edges, rows, W)
    i = N + b
    status = 0
    for r in range(count):
        p0, p1, p2 = rows[r, 0], rows[r, 1], rows[r, 2]
        delta = rows[r, 3]
        n0, n1, n2 = rows[r, 4], rows[r, 5], rows[r, 6]
        # contact point relative to the target centre, and the normal, in I
        dx = RT[0, 0] * p0 + RT[0, 1] * p1 + RT[0, 2] * p2
        dy = RT[1, 0] * p0 + RT[1, 1] * p1 + RT[1, 2] * p2
        dz = RT[2, 0] * p0 + RT[2, 1] * p1 + RT[2, 2] * p2
        mx = RT[0, 0] * n0 + RT[0, 1] * n1 + RT[0, 2] * n2
        my = RT[1, 0] * n0 + RT[1, 1] * n1 + RT[1, 2] * n2
        mz = RT[2, 0] * n0 + RT[2, 1] * n1 + RT[2, 2] * n2
        ox = tr[0] + dx - x[i, 0]
        oy = tr[1] + dy - x[i, 1]
        oz = tr[2] + dz - x[i, 2]
        rows[r, 0], rows[r, 1], rows[r, 2], rows[r, 3] = delta, mx, my, mz
        rows[r, 4], rows[r, 5], rows[r, 6] = ox, oy, oz
        if delta > stats[2]:
            stats[2] = delta
            stats[3] = i
            if delta > cparams.max_penetration:
                status = 3
                stats[4] = i
        _module_point_force(
            i, b, ox, oy, oz, dx, dy, dz, delta, mx, my, mz, v, tv, w_I, wT_I, cparams, flags,
            damped, F, tau, FT, tauT, f,
        )  # fmt: skip
    for r in range(count, nf):
        rows[r, 0] = 0.0
    return status


@njit(cache=True)
def grip_bonds(x, v, N, M, tr, tv, RT, wT_I, q, L, hw, inertia_B, cparams, latch, F, tau, FT,
               tauT, W):  # fmt: skip
    """Gripper bonds: a latched module corner c (body point ``latch[1:4]``) is held to its
    anchor a on the target (T point ``latch[4:7]``) by F = −k (c − a) − d (ċ − ȧ), applied
    to the module at c and, reversed, to the target at c (momentum conserved exactly)."""
    R = W[S.GRIP_R : S.GRIP_R + 3]
    w_B = W[S.GRIP_W_B]
    w_I = W[S.GRIP_W_I]
    kg, dg = cparams.grip_stiffness, cparams.grip_damping
    for b in range(M):
        if latch[b, 0] == 0.0:
            continue
        i = N + b
        body_rates(q[b], L[b], hw[b], inertia_B[b], R, w_B, w_I)
        o0 = R[0, 0] * latch[b, 1] + R[0, 1] * latch[b, 2] + R[0, 2] * latch[b, 3]
        o1 = R[1, 0] * latch[b, 1] + R[1, 1] * latch[b, 2] + R[1, 2] * latch[b, 3]
        o2 = R[2, 0] * latch[b, 1] + R[2, 1] * latch[b, 2] + R[2, 2] * latch[b, 3]
        a0 = tr[0] + RT[0, 0] * latch[b, 4] + RT[0, 1] * latch[b, 5] + RT[0, 2] * latch[b, 6]
        a1 = tr[1] + RT[1, 0] * latch[b, 4] + RT[1, 1] * latch[b, 5] + RT[1, 2] * latch[b, 6]
        a2 = tr[2] + RT[2, 0] * latch[b, 4] + RT[2, 1] * latch[b, 5] + RT[2, 2] * latch[b, 6]
        c0, c1, c2 = x[i, 0] + o0, x[i, 1] + o1, x[i, 2] + o2
        # velocities of the module corner and of the target's material point at a
        vc0 = v[i, 0] + w_I[1] * o2 - w_I[2] * o1
        vc1 = v[i, 1] + w_I[2] * o0 - w_I[0] * o2
        vc2 = v[i, 2] + w_I[0] * o1 - w_I[1] * o0
        e0, e1, e2 = a0 - tr[0], a1 - tr[1], a2 - tr[2]
        va0 = tv[0] + wT_I[1] * e2 - wT_I[2] * e1
        va1 = tv[1] + wT_I[2] * e0 - wT_I[0] * e2
        va2 = tv[2] + wT_I[0] * e1 - wT_I[1] * e0
        f0 = -kg * (c0 - a0) - dg * (vc0 - va0)
        f1 = -kg * (c1 - a1) - dg * (vc1 - va1)
        f2 = -kg * (c2 - a2) - dg * (vc2 - va2)
        F[i, 0] += f0
        F[i, 1] += f1
        F[i, 2] += f2
        FT[0] -= f0
        FT[1] -= f1
        FT[2] -= f2
        tau[b, 0] += o1 * f2 - o2 * f1
        tau[b, 1] += o2 * f0 - o0 * f2
        tau[b, 2] += o0 * f1 - o1 * f0
        d0, d1, d2 = c0 - tr[0], c1 - tr[1], c2 - tr[2]
        tauT[0] -= d1 * f2 - d2 * f1
        tauT[1] -= d2 * f0 - d0 * f2
        tauT[2] -= d0 * f1 - d1 * f0


@njit(cache=True)
def _inv_mass_along(m, R, inertia, ox, oy, oz, ux, uy, uz):
    """1/m_eff of a rigid body at lever o (I) along unit u: 1/m + (o×u)·I_I⁻¹(o×u)."""
    cx, cy, cz = oy * uz - oz * uy, oz * ux - ox * uz, ox * uy - oy * ux
    s = 0.0
    for a in range(3):
        ca = R[0, a] * cx + R[1, a] * cy + R[2, a] * cz
        s += ca * ca / inertia[a]
    return 1.0 / m + s


@njit(cache=True)
def contact_implicit(
    h, x, v, q, L, hw, tr, tv, tq, tL, mass, inertia_B, N, M, tkind, t_mass, t_inertia,
    radius, normals, offsets, verts, edges, tol, bradius, box_B, cparams, flags, n_e, in_c,
    n_em, in_cm, latch, ccache, prm_n, prm_m, fc_n, fc_m, v_prev, W,
):  # fmt: skip
    """IMEX contact step: contact damping and friction implicit, point by point.

    For each contact (node or module corner) with normal n and effective mass m (node
    mass; for a module corner the rigid-body effective mass along each direction), given
    the predicted relative velocity u* (already holding the explicit Hertz force):
      normal:     u_n' = u_n* / (1 + h d_c / m), unless that makes f_N = f_el − d_c u_n' < 0,
                  then f_N = 0 (u_n' = u_n* − h f_el / m): the contact never pulls;
      tangential: slip s' solves s' + (h f_N / m) φ(s') = |u_t*| (Anderson φ), along u_t*.
    The target is frozen within the update; the impulse −J goes to a dynamic target at the
    contact point, so momentum is conserved exactly. ``fc_n``/``fc_m``: the friction
    solver's constants of ``prm_n``/``prm_m`` (``sim.physics.contact.forces.friction_constants``,
    computed once per ``run_steps`` call).
    """
    if tkind == TARGET_NONE:
        return
    RT = W[S.IMP_R : S.IMP_R + 3]
    wT_B = W[S.IMP_W_B]
    wT_I = W[S.IMP_W_I]
    W[S.IMP_H0, :] = 0.0
    body_rates(tq, tL, W[S.IMP_H0], t_inertia, RT, wT_B, wT_I)
    JT = W[S.IMP_J]
    tauJ = W[S.IMP_TAU_J]
    JT[:] = 0.0
    tauJ[:] = 0.0
    expo = cparams.exponent
    fric = flags.friction
    if flags.contact:
        Kn, dn = cparams.node_stiffness, cparams.node_damping
        # target velocity at the origin and its rate: scalars (the sums stay in registers)
        tv0, tv1, tv2 = tv[0], tv[1], tv[2]
        wt0, wt1, wt2 = wT_I[0], wT_I[1], wT_I[2]
        tr0, tr1, tr2 = tr[0], tr[1], tr[2]
        jt0 = jt1 = jt2 = tj0 = tj1 = tj2 = 0.0
        for i in range(N):
            if in_c[i] == 0:
                continue
            # depth and normal of this step's force pass (same positions and target pose)
            delta, mx, my, mz = ccache[i, 0], ccache[i, 1], ccache[i, 2], ccache[i, 3]
            if delta <= 0.0:
                continue
            dx, dy, dz = x[i, 0] - tr0, x[i, 1] - tr1, x[i, 2] - tr2
            vt0 = tv0 + wt1 * dz - wt2 * dy
            vt1 = tv1 + wt2 * dx - wt0 * dz
            vt2 = tv2 + wt0 * dy - wt1 * dx
            ux, uy, uz = v[i, 0] - vt0, v[i, 1] - vt1, v[i, 2] - vt2
            m = mass[i]
            wx, wy, wz = v_prev[i, 0] - vt0, v_prev[i, 1] - vt1, v_prev[i, 2] - vt2
            jx, jy, jz = _implicit_point(
                h, m, m, ux, uy, uz, wx, wy, wz, mx, my, mz, Kn * hertz_pow(delta, expo), dn,
                fric, prm_n, fc_n,
            )  # fmt: skip
            v[i, 0] += jx / m
            v[i, 1] += jy / m
            v[i, 2] += jz / m
            jt0 -= jx
            jt1 -= jy
            jt2 -= jz
            tj0 -= dy * jz - dz * jy
            tj1 -= dz * jx - dx * jz
            tj2 -= dx * jy - dy * jx
        JT[0], JT[1], JT[2] = jt0, jt1, jt2
        tauJ[0], tauJ[1], tauJ[2] = tj0, tj1, tj2
    if flags.module_contact:
        Km, dm = cparams.module_stiffness, cparams.module_damping
        R = W[S.IMPM_R : S.IMPM_R + 3]
        w_B = W[S.IMPM_W_B]
        w_I = W[S.IMPM_W_I]
        for b in range(M):
            i = N + b
            for j in range(box_B.shape[0]):
                if in_cm[b, j] == 0:
                    continue
                body_rates(q[b], L[b], hw[b], inertia_B[b], R, w_B, w_I)
                ox = R[0, 0] * box_B[j, 0] + R[0, 1] * box_B[j, 1] + R[0, 2] * box_B[j, 2]
                oy = R[1, 0] * box_B[j, 0] + R[1, 1] * box_B[j, 1] + R[1, 2] * box_B[j, 2]
                oz = R[2, 0] * box_B[j, 0] + R[2, 1] * box_B[j, 1] + R[2, 2] * box_B[j, 2]
                dx, dy, dz = x[i, 0] - tr[0] + ox, x[i, 1] - tr[1] + oy, x[i, 2] - tr[2] + oz
                row = N + 8 * b + j
                delta, mx, my, mz = ccache[row, 0], ccache[row, 1], ccache[row, 2], ccache[row, 3]
                if delta <= 0.0:
                    continue
                _implicit_module_point(
                    h, i, b, ox, oy, oz, dx, dy, dz, delta, mx, my, mz, v, v_prev, mass, L, R,
                    inertia_B, w_I, tv, wT_I, Km, dm, expo, fric, prm_m, fc_m, JT, tauJ,
                )  # fmt: skip
            r0, nf = feature_rows(N, M, b, verts, edges)
            if ccache[r0, 0] <= 0.0:
                continue  # no feature contact (rows are filled from the first)
            body_rates(q[b], L[b], hw[b], inertia_B[b], R, w_B, w_I)
            for r in range(r0, r0 + nf):
                delta = ccache[r, 0]
                if delta <= 0.0:
                    break
                mx, my, mz = ccache[r, 1], ccache[r, 2], ccache[r, 3]
                ox, oy, oz = ccache[r, 4], ccache[r, 5], ccache[r, 6]
                dx, dy, dz = x[i, 0] - tr[0] + ox, x[i, 1] - tr[1] + oy, x[i, 2] - tr[2] + oz
                _implicit_module_point(
                    h, i, b, ox, oy, oz, dx, dy, dz, delta, mx, my, mz, v, v_prev, mass, L, R,
                    inertia_B, w_I, tv, wT_I, Km, dm, expo, fric, prm_m, fc_m, JT, tauJ,
                )  # fmt: skip
    if tkind == TARGET_DYNAMIC:
        for a in range(3):
            tv[a] += JT[a] / t_mass
            tL[a] += tauJ[a]


@njit(cache=True)
def _implicit_module_point(
    h, i, b, ox, oy, oz, dx, dy, dz, delta, mx, my, mz, v, v_prev, mass, L, R, inertia_B,
    w_I, tv, wT_I, Km, dm, expo, fric, prm_m, fc_m, JT, tauJ,
):  # fmt: skip
    """Implicit damping + friction at one module contact point: lever o (I) from the module
    centre, d (I) from the target centre, depth and normal m (I) of this step's force pass;
    the impulse goes to the module (v, L) and, reversed, into JT / tauJ for the target."""
    ux = v[i, 0] + w_I[1] * oz - w_I[2] * oy - (tv[0] + wT_I[1] * dz - wT_I[2] * dy)
    uy = v[i, 1] + w_I[2] * ox - w_I[0] * oz - (tv[1] + wT_I[2] * dx - wT_I[0] * dz)
    uz = v[i, 2] + w_I[0] * oy - w_I[1] * ox - (tv[2] + wT_I[0] * dy - wT_I[1] * dx)
    un = ux * mx + uy * my + uz * mz
    tx, ty, tz = ux - un * mx, uy - un * my, uz - un * mz
    st = math.sqrt(tx * tx + ty * ty + tz * tz)
    m_n = 1.0 / _inv_mass_along(mass[i], R, inertia_B[b], ox, oy, oz, mx, my, mz)
    m_t = m_n
    if st > 0.0:
        m_t = 1.0 / _inv_mass_along(mass[i], R, inertia_B[b], ox, oy, oz, tx / st, ty / st, tz / st)
    wx = ux + v_prev[i, 0] - v[i, 0]
    wy = uy + v_prev[i, 1] - v[i, 1]
    wz = uz + v_prev[i, 2] - v[i, 2]
    j0, j1, j2 = _implicit_point(
        h, m_n, m_t, ux, uy, uz, wx, wy, wz, mx, my, mz, Km * hertz_pow(delta, expo),
        dm, fric, prm_m, fc_m,
    )  # fmt: skip
    v[i, 0] += j0 / mass[i]
    v[i, 1] += j1 / mass[i]
    v[i, 2] += j2 / mass[i]
    JT[0] -= j0
    JT[1] -= j1
    JT[2] -= j2
    L[b, 0] += oy * j2 - oz * j1
    L[b, 1] += oz * j0 - ox * j2
    L[b, 2] += ox * j1 - oy * j0
    tauJ[0] -= dy * j2 - dz * j1
    tauJ[1] -= dz * j0 - dx * j2
    tauJ[2] -= dx * j1 - dy * j0


@njit(cache=True, inline="always")
def _implicit_point(h, m_n, m_t, ux, uy, uz, wx, wy, wz, nx, ny, nz, f_el, dc, fric, prm, fc):
    """Impulse (jx, jy, jz) (I) of the implicit damping + friction update of one contact
    point, as scalars (no array traffic: the caller keeps its sums in registers).

    u: predicted relative velocity (holding the explicit Hertz force); w: the relative
    velocity at the start of the step (selects the friction root: a sticking point stays
    stuck, ``sim.physics.contact.forces.slip_speed_solve_kernel``).
    """
    un = ux * nx + uy * ny + uz * nz
    un_new = un / (1.0 + h * dc / m_n)
    fN = f_el - dc * un_new
    if fN < 0.0:
        un_new = un - h * f_el / m_n
        fN = 0.0
    jn = m_n * (un_new - un)
    jx, jy, jz = jn * nx, jn * ny, jn * nz
    if fric and fN > 0.0:
        tx, ty, tz = ux - un * nx, uy - un * ny, uz - un * nz
        s0 = math.sqrt(tx * tx + ty * ty + tz * tz)
        if s0 > 0.0:
            wn = wx * nx + wy * ny + wz * nz
            s_prev = math.sqrt((wx - wn * nx) ** 2 + (wy - wn * ny) ** 2 + (wz - wn * nz) ** 2)
            s = slip_speed_solve(s0, h * fN / m_t, s_prev, prm, fc)
            jt = m_t * (s - s0) / s0
            jx += jt * tx
            jy += jt * ty
            jz += jt * tz
    return jx, jy, jz


@njit(cache=True, fastmath=FAST)
def tree_solve(h, x, v, q, L, hw, mass, parent, l0, kk, dd, point_body, attach_B, inertia_B,
               flags, order, F, dv, Dm, rhs, Bm, W):  # fmt: skip
    """Linearly implicit backward Euler velocity increment on the tether tree.

    Solves (M + h D + h² K) Δv = h F − h² K v exactly, where K and D are the tether's
    stiffness and damping Jacobians (3 × 3 blocks per taut segment, the geometric term
    included; zero when slack) — the matrix of a tree, so eliminating leaves first
    (parent[i] < i) has no fill-in: O(P) work with symmetric 3 × 3 blocks (stored as 6
    numbers: xx, xy, xz, yy, yz, zz). Module rotation and the attachment lever are
    explicit. ``order`` (P − 1,): the non-root points by depth, deepest first — siblings
    at one depth are independent, so the arms' elimination chains interleave (the CPU
    overlaps them). Result in ``dv`` (P, 3); Dm (P, 6), rhs (P, 3), Bm (P, 6) workspaces.
    """
    P = x.shape[0]
    R = W[S.TREE_R : S.TREE_R + 3]
    w_B = W[S.TREE_W_B]
    w_I = W[S.TREE_W_I]
    d_on = flags.damping
    for i in range(P):
        m = mass[i]
        Dm[i, 0], Dm[i, 1], Dm[i, 2], Dm[i, 3], Dm[i, 4], Dm[i, 5] = m, 0.0, 0.0, m, 0.0, m
        rhs[i, 0], rhs[i, 1], rhs[i, 2] = h * F[i, 0], h * F[i, 1], h * F[i, 2]
    h2 = h * h
    for i in range(1, P):
        p = parent[i]
        b = point_body[i]
        cx, cy, cz = x[i, 0], x[i, 1], x[i, 2]
        ux, uy, uz = v[i, 0], v[i, 1], v[i, 2]
        if b >= 0:
            body_rates(q[b], L[b], hw[b], inertia_B[b], R, w_B, w_I)
            ax = R[0, 0] * attach_B[b, 0] + R[0, 1] * attach_B[b, 1] + R[0, 2] * attach_B[b, 2]
            ay = R[1, 0] * attach_B[b, 0] + R[1, 1] * attach_B[b, 1] + R[1, 2] * attach_B[b, 2]
            az = R[2, 0] * attach_B[b, 0] + R[2, 1] * attach_B[b, 1] + R[2, 2] * attach_B[b, 2]
            cx, cy, cz = cx + ax, cy + ay, cz + az
            ux += w_I[1] * az - w_I[2] * ay
            uy += w_I[2] * ax - w_I[0] * az
            uz += w_I[0] * ay - w_I[1] * ax
        r0, r1, r2 = cx - x[p, 0], cy - x[p, 1], cz - x[p, 2]
        ln = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
        for c in range(6):
            Bm[i, c] = 0.0
        if not flags.elastic or ln <= 0.0:
            continue
        s0, s1, s2 = r0 / ln, r1 / ln, r2 / ln
        d0, d1, d2 = ux - v[p, 0], uy - v[p, 1], uz - v[p, 2]
        sd = d0 * s0 + d1 * s1 + d2 * s2
        if ln > l0[i]:
            T = kk[i] * (ln - l0[i])
            if d_on:
                T += dd[i] * sd
            if T <= 0.0:
                continue
            g = kk[i] * (1.0 - l0[i] / ln)  # geometric (transverse) stiffness T_el / l
        elif ln + h * sd > l0[i]:
            # slack now, taut by the end of the step (a snap): linearise the spring from
            # here, T_lin = k (l − l0) + d l̇ (< 0 now), so the step sees the end-of-step
            # stretch instead of integrating the snap explicitly
            T = kk[i] * (ln - l0[i]) + (dd[i] * sd if d_on else 0.0)
            rhs[i, 0] -= h * T * s0
            rhs[i, 1] -= h * T * s1
            rhs[i, 2] -= h * T * s2
            rhs[p, 0] += h * T * s0
            rhs[p, 1] += h * T * s1
            rhs[p, 2] += h * T * s2
            g = 0.0
        else:
            continue
        # block B = h D + h² K = (h² (k − g) + h d) s sᵀ + h² g I
        a = h2 * (kk[i] - g) + (h * dd[i] if d_on else 0.0)
        e = h2 * g
        b0, b1, b2 = a * s0 * s0 + e, a * s0 * s1, a * s0 * s2
        b3, b4, b5 = a * s1 * s1 + e, a * s1 * s2, a * s2 * s2 + e
        Bm[i, 0], Bm[i, 1], Bm[i, 2], Bm[i, 3], Bm[i, 4], Bm[i, 5] = b0, b1, b2, b3, b4, b5
        # h² K du with K = (k − g) s sᵀ + g I
        kc = h2 * (kk[i] - g) * sd
        k0, k1, k2 = kc * s0 + e * d0, kc * s1 + e * d1, kc * s2 + e * d2
        rhs[i, 0] -= k0
        rhs[i, 1] -= k1
        rhs[i, 2] -= k2
        rhs[p, 0] += k0
        rhs[p, 1] += k1
        rhs[p, 2] += k2
        for c in range(6):
            Dm[i, c] += Bm[i, c]
            Dm[p, c] += Bm[i, c]
    # eliminate leaves first: D_p ← D_p − B D_i⁻¹ B,  r_p ← r_p + B D_i⁻¹ r_i
    for k in range(order.shape[0]):
        i = order[k]
        _inv_sym(Dm, i)  # Dm[i] now holds D_i⁻¹
        p = parent[i]
        b0, b1, b2, b3, b4, b5 = Bm[i, 0], Bm[i, 1], Bm[i, 2], Bm[i, 3], Bm[i, 4], Bm[i, 5]
        if b0 == 0.0 and b3 == 0.0 and b5 == 0.0:
            continue  # slack: no coupling
        i0, i1, i2, i3, i4, i5 = Dm[i, 0], Dm[i, 1], Dm[i, 2], Dm[i, 3], Dm[i, 4], Dm[i, 5]
        # C = B D⁻¹ (general 3 × 3)
        c00 = b0 * i0 + b1 * i1 + b2 * i2
        c01 = b0 * i1 + b1 * i3 + b2 * i4
        c02 = b0 * i2 + b1 * i4 + b2 * i5
        c10 = b1 * i0 + b3 * i1 + b4 * i2
        c11 = b1 * i1 + b3 * i3 + b4 * i4
        c12 = b1 * i2 + b3 * i4 + b4 * i5
        c20 = b2 * i0 + b4 * i1 + b5 * i2
        c21 = b2 * i1 + b4 * i3 + b5 * i4
        c22 = b2 * i2 + b4 * i4 + b5 * i5
        ri0, ri1, ri2 = rhs[i, 0], rhs[i, 1], rhs[i, 2]
        rhs[p, 0] += c00 * ri0 + c01 * ri1 + c02 * ri2
        rhs[p, 1] += c10 * ri0 + c11 * ri1 + c12 * ri2
        rhs[p, 2] += c20 * ri0 + c21 * ri1 + c22 * ri2
        # C B (symmetric)
        Dm[p, 0] -= c00 * b0 + c01 * b1 + c02 * b2
        Dm[p, 1] -= c00 * b1 + c01 * b3 + c02 * b4
        Dm[p, 2] -= c00 * b2 + c01 * b4 + c02 * b5
        Dm[p, 3] -= c10 * b1 + c11 * b3 + c12 * b4
        Dm[p, 4] -= c10 * b2 + c11 * b4 + c12 * b5
        Dm[p, 5] -= c20 * b2 + c21 * b4 + c22 * b5
    _inv_sym(Dm, 0)
    for k in range(-1, order.shape[0]):
        i = 0 if k < 0 else order[order.shape[0] - 1 - k]
        i0, i1, i2, i3, i4, i5 = Dm[i, 0], Dm[i, 1], Dm[i, 2], Dm[i, 3], Dm[i, 4], Dm[i, 5]
        t0, t1, t2 = rhs[i, 0], rhs[i, 1], rhs[i, 2]
        if i > 0:
            p = parent[i]
            b0, b1, b2, b3, b4, b5 = Bm[i, 0], Bm[i, 1], Bm[i, 2], Bm[i, 3], Bm[i, 4], Bm[i, 5]
            t0 += b0 * dv[p, 0] + b1 * dv[p, 1] + b2 * dv[p, 2]
            t1 += b1 * dv[p, 0] + b3 * dv[p, 1] + b4 * dv[p, 2]
            t2 += b2 * dv[p, 0] + b4 * dv[p, 1] + b5 * dv[p, 2]
        dv[i, 0] = i0 * t0 + i1 * t1 + i2 * t2
        dv[i, 1] = i1 * t0 + i3 * t1 + i4 * t2
        dv[i, 2] = i2 * t0 + i4 * t1 + i5 * t2


@njit(cache=True, fastmath=FAST)
def _inv_sym(D, i):
    """In place: row i of D (symmetric 3 × 3 as xx, xy, xz, yy, yz, zz) ← its inverse."""
    a, b, c, d, e, f = D[i, 0], D[i, 1], D[i, 2], D[i, 3], D[i, 4], D[i, 5]
    A = d * f - e * e
    B = c * e - b * f
    C = b * e - c * d
    det = a * A + b * B + c * C
    inv = 1.0 / det
    D[i, 0] = A * inv
    D[i, 1] = B * inv
    D[i, 2] = C * inv
    D[i, 3] = (a * f - c * c) * inv
    D[i, 4] = (b * c - a * e) * inv
    D[i, 5] = (a * d - b * b) * inv


@njit(cache=True)
def model_forces(m, dat, explicit_contact_damping, F, tau, FT, tauT, stats):
    """``compute_forces`` of model ``m`` (``KernelModel``) at ``dat`` (``KernelData``),
    contact caches updated as in a step; for tests and diagnostics."""
    W = np.zeros((S.WORK_ROWS, 3))
    WM = np.zeros((3, m.inertia_B.shape[0], 3))
    return compute_forces(
        dat.x, dat.v, dat.q, dat.L, dat.hw, dat.tr, dat.tv, dat.tq, dat.tL,
        m.mass, m.parent, m.l0, m.k, m.d, m.point_body, m.attach_B, m.inertia_B, dat.thrust_B,
        dat.torque_B, m.drag_factor, m.air_velocity_I, m.node_radius, m.target_kind,
        m.target_inertia, m.normals, m.offsets, m.vertices, m.edges, m.contact_tol,
        m.bounding_radius, m.box_B, m.contact, m.forces, dat.n_e, dat.in_c, dat.n_em, dat.in_cm,
        dat.latch, dat.ccache, explicit_contact_damping, True, F, tau, FT, tauT, stats, W, WM,
    )  # fmt: skip
