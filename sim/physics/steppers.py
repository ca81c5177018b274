"""Compiled time steppers: symplectic Euler (IMEX), linearly implicit Euler on the tree, RK4.

``run_steps`` advances ``nsteps`` steps of one method inside compiled code and returns
a status code (see ``sim.physics.kernels``) and the number of steps completed.

* ``SYMPLECTIC_EULER`` (IMEX). Velocities first from the explicit forces (tether, drag,
  thrust, Hertz elastic contact), then contact damping and friction implicitly point by
  point (``contact_implicit``), then positions and attitudes from the new velocities.
  Order 1 (2 for the conservative, contact-free part: it is symplectic, so energy
  errors stay bounded, O(h), without drift); stable for h ω ≤ 2(√(1+ζ²) − ζ) on the
  highest tether mode (ω, modal damping ratio ζ).
* ``IMPLICIT_EULER``: linearly implicit backward Euler — one Newton step per time step of
  (M + h D + h² K) Δv = h F − h² K v on the tether tree (exact O(P) elimination), then
  the same implicit contact update, then x ← x + h v'. Order 1; A-stable (L-stable) for
  the tether's linearised modes (it damps the unresolved high modes), so its step is
  bounded by the explicit Hertz contact stiffness and accuracy, not by the tether.
* ``RK4``: classical explicit Runge–Kutta on everything, contact damping and friction
  explicit (the reference for smooth, contact-free scenes). Order 4; stable for |h λ|
  inside RK4's region (≈ 2.83 on the imaginary axis).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sim.physics import scratch as S  # noqa: N812 (the scratch rows' names)
from sim.physics.contact.forces import friction_constants
from sim.physics.contact.segments import (
    self_contact_candidates_kernel,
    self_contact_forces_kernel,
)
from sim.physics.kernels import (
    IMPLICIT_EULER,
    RK4,
    SELF_MARGIN,
    SYMPLECTIC_EULER,
    TARGET_DYNAMIC,
    TARGET_NONE,
    body_rates,
    compute_forces,
    contact_depth,
    contact_implicit,
    contact_points,
    module_attachment,
    module_features_T,
    module_thrust,
    quat_integrate,
    quat_to_R,
    segment_tension,
    strain_guard,
    tree_solve,
)


@njit(cache=True)
def _moved_beyond(x, x_ref, n, dist):
    """True if one of the first ``n`` points moved more than ``dist`` (m, per axis bound
    dist/√3 — conservative) from ``x_ref``."""
    lim = dist / math.sqrt(3.0)
    for i in range(n):
        for a in range(3):
            if abs(x[i, a] - x_ref[i, a]) > lim:
                return True
    return False


@njit(cache=True)
def _kick_drift(h, mass, F, x, v):
    """Fused symplectic-Euler point update, one pass: v ← v + h F/m, x ← x + h v.
    Returns the sum of the new positions and velocities (non-finite iff one of them is:
    the NaN guard's test, ``_finite_check`` only runs to name the point)."""
    acc = 0.0
    for i in range(x.shape[0]):
        im = h / mass[i]
        for a in range(3):
            va = v[i, a] + im * F[i, a]
            v[i, a] = va
            xa = x[i, a] + h * va
            x[i, a] = xa
            acc += xa + va
    return acc


@njit(cache=True)
def _drift(h, x, v):
    """x ← x + h v in one pass; returns the sum of the new positions and velocities
    (non-finite iff one of them is, as in ``_kick_drift``)."""
    acc = 0.0
    for i in range(x.shape[0]):
        for a in range(3):
            va = v[i, a]
            xa = x[i, a] + h * va
            x[i, a] = xa
            acc += xa + va
    return acc


@njit(cache=True)
def _advance_bodies(h, q, L, hw, inertia_B, tr, tv, tq, tL, tkind, t_inertia, W):
    M = q.shape[0]
    R = W[S.ADV_R : S.ADV_R + 3]
    w_B = W[S.ADV_W_B]
    w_I = W[S.ADV_W_I]
    for b in range(M):
        body_rates(q[b], L[b], hw[b], inertia_B[b], R, w_B, w_I)
        quat_integrate(q[b], w_B, h)
    if tkind != TARGET_NONE:
        for a in range(3):
            tr[a] += h * tv[a]
        W[S.ADV_H0, :] = 0.0
        body_rates(tq, tL, W[S.ADV_H0], t_inertia, R, w_B, w_I)
        quat_integrate(tq, w_B, h)


@njit(cache=True)
def _finite_check(x, v, stats):
    """1 (and the first bad point in stats[4]) if any position or velocity is NaN/inf.

    One sum first (NaN and inf propagate through it, inf − inf gives NaN), the scan for
    the point only when the sum is not finite."""
    acc = 0.0
    for i in range(x.shape[0]):
        acc += x[i, 0] + x[i, 1] + x[i, 2] + v[i, 0] + v[i, 1] + v[i, 2]
    if math.isfinite(acc):
        return 0
    for i in range(x.shape[0]):
        for a in range(3):
            if not (math.isfinite(x[i, a]) and math.isfinite(v[i, a])):
                stats[4] = i
                return 1
    stats[4] = -1
    return 1  # the sum overflowed although every entry is finite: still a blow-up


@njit(cache=True)
def _qdot(q, w_B, out):
    """out = ½ q ⊗ (w_B, 0)."""
    px, py, pz, pw = q[0], q[1], q[2], q[3]
    rx, ry, rz = w_B[0], w_B[1], w_B[2]
    out[0] = 0.5 * (pw * rx + (py * rz - pz * ry))
    out[1] = 0.5 * (pw * ry + (pz * rx - px * rz))
    out[2] = 0.5 * (pw * rz + (px * ry - py * rx))
    out[3] = 0.5 * (-(px * rx + py * ry + pz * rz))


@njit(cache=True)
def run_steps(method, nsteps, h, m, dat, stats):
    """Advance ``dat`` (``KernelData``) in place by ``nsteps`` steps of size ``h`` (s) of
    ``method`` on model ``m`` (``KernelModel``).

    Returns (status, steps_done); on a non-zero status the state is the one at the
    failing step and ``stats[4]`` names the point.
    """
    mass, parent, l0, kk, dd = m.mass, m.parent, m.l0, m.k, m.d
    point_body, attach_B, inertia_B = m.point_body, m.attach_B, m.inertia_B
    drag_factor, air_v, node_radius = m.drag_factor, m.air_velocity_I, m.node_radius
    tkind, t_mass, t_inertia = m.target_kind, m.target_mass, m.target_inertia
    normals, offsets, verts, edges, tol = m.normals, m.offsets, m.vertices, m.edges, m.contact_tol
    bradius, box_B, cparams, flags = m.bounding_radius, m.box_B, m.contact, m.forces
    prm_n, prm_m, order = m.prm_node, m.prm_module, m.elim_order
    x, v, q, L, hw, tr, tv, tq = dat.x, dat.v, dat.q, dat.L, dat.hw, dat.tr, dat.tv, dat.tq
    tL = dat.tL
    n_e, in_c, n_em, in_cm, latch = dat.n_e, dat.in_c, dat.n_em, dat.in_cm, dat.latch
    ccache = dat.ccache
    thrust_B, torque_B, wheel_tq_B = dat.thrust_B, dat.torque_B, dat.wheel_torque_B
    P = x.shape[0]
    M = q.shape[0]
    F = np.zeros((P, 3))
    tau = np.zeros((M, 3))
    FT = np.zeros(3)
    tauT = np.zeros(3)
    dv = np.zeros((P, 3))
    Dm = np.zeros((P, 6))
    rhs = np.zeros((P, 3))
    Bm = np.zeros((P, 6))
    v_prev = np.zeros((P, 3))
    W = np.zeros((S.WORK_ROWS, 3))
    WM = np.zeros((3, M, 3))
    dynamic = tkind == TARGET_DYNAMIC
    use_contact = tkind != TARGET_NONE and (flags.contact or flags.module_contact)
    fc_n = friction_constants(prm_n)  # the friction solver's constants, once per call
    fc_m = friction_constants(prm_m)
    # tether self-contact: capsules of radius node_radius on the node–node segments
    use_self = flags.self_contact and method != RK4
    n_seg = P - M - 1 if use_self else 0
    segs = np.empty((n_seg, 2), dtype=np.int64)
    k = 0
    for i in range(1, P - M):
        if k < n_seg:
            segs[k, 0] = parent[i]
            segs[k, 1] = i
            k += 1
    pairs = np.empty((max(n_seg * (n_seg - 1) // 2, 1), 2), dtype=np.int64)
    n_pairs = -1
    x_ref = x.copy() if use_self else x[:0].copy()
    reach = 2.0 * node_radius + SELF_MARGIN
    if method == RK4:
        return _run_rk4(
            nsteps, h, mass, parent, l0, kk, dd, point_body, attach_B, inertia_B, thrust_B,
            torque_B, wheel_tq_B, drag_factor, air_v, node_radius, tkind, t_mass, t_inertia,
            normals, offsets, verts, edges, tol, bradius, box_B, cparams, flags,
            x, v, q, L, hw, tr, tv, tq, tL, n_e, in_c, n_em, in_cm, latch, ccache, stats,
        )  # fmt: skip
    if (
        method == SYMPLECTIC_EULER
        and tkind == TARGET_NONE
        and not (flags.drag or flags.thrust or use_self)
    ):
        return _run_tether_se(
            nsteps, h, mass, parent, l0, kk, dd, point_body, attach_B, inertia_B, wheel_tq_B,
            flags, x, v, q, L, hw, tr, tv, tq, tL, t_inertia, stats, W, WM,
        )  # fmt: skip
    # symplectic Euler with contact (no drag, no self-contact): contact forces first, then
    # the tether forces and the kick in one leaves-first pass
    fused = method == SYMPLECTIC_EULER and use_contact and not (flags.drag or use_self)
    for step in range(nsteps):
        if fused:
            st_c = _contact_forces_first(
                x, v, q, L, hw, tr, tv, tq, tL, inertia_B, attach_B, thrust_B, torque_B,
                node_radius, t_inertia, normals, offsets, verts, edges, tol, bradius, box_B,
                cparams, flags, n_e, in_c, n_em, in_cm, latch, ccache, F, tau, FT, tauT, stats,
                W, WM,
            )  # fmt: skip
            st = _tether_kick_pass(
                h, mass, parent, l0, kk, dd, point_body, flags, x, v, v_prev, F, tau, stats, WM
            )
            if st_c != 0:
                st = st_c
            if st != 0:
                v[:] = v_prev  # the state at the failing step
                if st == 2:
                    stats[4] = stats[1]
                return st, step
        else:
            # (v_prev, the start-of-step velocity the friction root choice needs, is copied
            # in the kick loop below: nothing before it changes v)
            st = compute_forces(
                x, v, q, L, hw, tr, tv, tq, tL,
                mass, parent, l0, kk, dd, point_body, attach_B, inertia_B, thrust_B, torque_B,
                drag_factor, air_v, node_radius, tkind, t_inertia, normals, offsets, verts, edges,
                tol, bradius, box_B, cparams, flags, n_e, in_c, n_em, in_cm, latch, ccache, False,
                True, F, tau, FT, tauT, stats, W, WM,
            )  # fmt: skip
            if st != 0:
                if st == 2:
                    stats[4] = stats[1]
                return st, step
            if use_self:
                if n_pairs < 0 or _moved_beyond(x, x_ref, P - M, 0.5 * SELF_MARGIN):
                    n_pairs = self_contact_candidates_kernel(x, segs, reach, pairs)
                    x_ref[:] = x
                self_contact_forces_kernel(x, v, segs, pairs[:n_pairs], node_radius, prm_n, F)
            if method != IMPLICIT_EULER and not use_contact:
                # no implicit contact pass between kick and drift: one fused pass over points
                for b in range(M):
                    for a in range(3):
                        L[b, a] += h * tau[b, a]
                        hw[b, a] += h * wheel_tq_B[b, a]
                if dynamic:
                    for a in range(3):
                        tv[a] += h * FT[a] / t_mass
                        tL[a] += h * tauT[a]
                acc = _kick_drift(h, mass, F, x, v)
                _advance_bodies(h, q, L, hw, inertia_B, tr, tv, tq, tL, tkind, t_inertia, W)
                if not math.isfinite(acc) and _finite_check(x, v, stats):
                    return 1, step + 1
                continue
        if method == IMPLICIT_EULER:
            tree_solve(
                h, x, v, q, L, hw, mass, parent, l0, kk, dd, point_body, attach_B, inertia_B,
                flags, order, F, dv, Dm, rhs, Bm, W,
            )  # fmt: skip
            for i in range(P):
                for a in range(3):
                    v_prev[i, a] = v[i, a]
                    v[i, a] += dv[i, a]
        elif not fused:
            for i in range(P):
                im = h / mass[i]
                for a in range(3):
                    v_prev[i, a] = v[i, a]
                    v[i, a] += im * F[i, a]
        for b in range(M):
            for a in range(3):
                L[b, a] += h * tau[b, a]
                hw[b, a] += h * wheel_tq_B[b, a]
        if dynamic:
            for a in range(3):
                tv[a] += h * FT[a] / t_mass
                tL[a] += h * tauT[a]
        if use_contact:
            contact_implicit(
                h, x, v, q, L, hw, tr, tv, tq, tL, mass, inertia_B, P - M, M, tkind, t_mass,
                t_inertia, node_radius, normals, offsets, verts, edges, tol, bradius, box_B,
                cparams, flags, n_e, in_c, n_em, in_cm, latch, ccache, prm_n, prm_m, fc_n, fc_m,
                v_prev, W,
            )  # fmt: skip
        acc = _drift(h, x, v)
        _advance_bodies(h, q, L, hw, inertia_B, tr, tv, tq, tL, tkind, t_inertia, W)
        if not math.isfinite(acc) and _finite_check(x, v, stats):
            return 1, step + 1
    return 0, nsteps


@njit(cache=True, fastmath={"reassoc", "contract", "arcp"})
def _tether_se_pass(h, mass, parent, l0, kk, dd, point_body, attach_B, inertia_B, flags,
                    x, v, xn, vn, q, L, hw, F, tau, stats, W, WM):  # fmt: skip
    """One symplectic-Euler step of a tether-only plant (no target, drag, thrust or
    self-contact) in ONE pass over the segments, leaves first.

    Visiting i = P−1 … 1 (``parent[i] < i``), every segment touching point i — its own and
    its children's (j > i) — is done when segment i is, so point i is kicked and drifted
    right there: v' = v + h F/m into ``vn``, x' = x + h v' into ``xn`` (the old state stays
    intact for the guards); ``F`` rows are re-zeroed as they are consumed. Forces are those
    of ``compute_forces`` (the same ``segment_tension``: pull-only Kelvin–Voigt, modules at
    their attachment levers).
    Returns (status 0 | 2 strain, Σ x' + v' — non-finite iff the new state is).
    """
    P = x.shape[0]
    M = q.shape[0]
    N = P - M
    R = W[S.FORCES_R : S.FORCES_R + 3]
    w_B = W[S.FORCES_W_B]
    w_I = W[S.FORCES_W_I]
    A = WM[S.WM_ATTACH]
    vA = WM[S.WM_ATTACH_V]
    a_I = WM[S.WM_LEVER]
    for b in range(M):
        module_attachment(b, N, x, v, q, L, hw, inertia_B, attach_B, R, w_B, w_I, A, vA, a_I)
        for a in range(3):
            tau[b, a] = 0.0
    use_damp = flags.damping
    use_el = flags.elastic
    smax = stats[0]
    imax = stats[1]
    acc = 0.0
    for i in range(P - 1, -1, -1):
        if i > 0:
            p = parent[i]
            b = point_body[i]
            if b >= 0:
                cx, cy, cz = A[b, 0], A[b, 1], A[b, 2]
                ux, uy, uz = vA[b, 0], vA[b, 1], vA[b, 2]
            else:
                cx, cy, cz = x[i, 0], x[i, 1], x[i, 2]
                ux, uy, uz = v[i, 0], v[i, 1], v[i, 2]
            _, _, _, _, pull, fx, fy, fz, smax, imax = segment_tension(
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
        im = h / mass[i]
        for a in range(3):
            va = v[i, a] + im * F[i, a]
            F[i, a] = 0.0
            vn[i, a] = va
            xa = x[i, a] + h * va
            xn[i, a] = xa
            acc += xa + va
    stats[0] = smax
    stats[1] = imax
    return (2 if strain_guard(stats) else 0), acc


@njit(cache=True)
def _contact_forces_first(
    x, v, q, L, hw, tr, tv, tq, tL, inertia_B, attach_B, thrust_B, torque_B, node_radius,
    t_inertia, normals, offsets, verts, edges, tol, bradius, box_B, cparams, flags, n_e, in_c,
    n_em, in_cm, latch, ccache, F, tau, FT, tauT, stats, W, WM,
):  # fmt: skip
    """The non-tether part of ``compute_forces`` (update on, contact damping implicit): F,
    tau, FT, tauT zeroed, thrust, the module attachment points (WM: A, vA, a_I, for the
    tether pass) and the contact forces. Returns the contact guard status."""
    N = x.shape[0] - q.shape[0]
    M = q.shape[0]
    F[:] = 0.0
    tau[:] = 0.0
    FT[:] = 0.0
    tauT[:] = 0.0
    R = W[S.FORCES_R : S.FORCES_R + 3]
    w_B = W[S.FORCES_W_B]
    w_I = W[S.FORCES_W_I]
    A = WM[S.WM_ATTACH]
    vA = WM[S.WM_ATTACH_V]
    a_I = WM[S.WM_LEVER]
    for b in range(M):
        module_attachment(b, N, x, v, q, L, hw, inertia_B, attach_B, R, w_B, w_I, A, vA, a_I)
        if flags.thrust:
            module_thrust(b, N, R, thrust_B, torque_B, F, tau)
    RT = W[S.TARGET_R : S.TARGET_R + 3]
    quat_to_R(tq, RT)
    wT_B = W[S.TARGET_W_B]
    wT_I = W[S.TARGET_W_I]
    W[S.TARGET_H0, :] = 0.0
    body_rates(tq, tL, W[S.TARGET_H0], t_inertia, RT, wT_B, wT_I)
    return contact_points(
        x, v, N, M, tr, tv, RT, wT_I, node_radius, normals, offsets, verts, edges, tol, bradius,
        box_B, q, L, hw, inertia_B, cparams, flags, n_e, in_c, n_em, in_cm, latch, ccache,
        False, True, F, tau, FT, tauT, stats, W[S.TARGET_P], W,
    )  # fmt: skip


@njit(cache=True, fastmath={"reassoc", "contract", "arcp"})
def _tether_kick_pass(h, mass, parent, l0, kk, dd, point_body, flags, x, v, v_prev, F, tau,
                      stats, WM):  # fmt: skip
    """Tether forces (``segment_tension``, as in ``compute_forces``) added to F / tau, and the
    explicit kick, in ONE pass over the segments, leaves first (as ``_tether_se_pass``):
    point i is done once segment i is, so there v_prev[i] ← v[i], v[i] ← v[i] + h F[i]/m;
    every tension reads start-of-step velocities. Positions are not moved (the implicit
    contact pass follows). Returns 2 on the strain guard, else 0."""
    P = x.shape[0]
    A = WM[S.WM_ATTACH]
    vA = WM[S.WM_ATTACH_V]
    a_I = WM[S.WM_LEVER]
    use_damp = flags.damping
    use_el = flags.elastic
    smax = stats[0]
    imax = stats[1]
    for i in range(P - 1, -1, -1):
        if i > 0:
            p = parent[i]
            b = point_body[i]
            if b >= 0:
                cx, cy, cz = A[b, 0], A[b, 1], A[b, 2]
                ux, uy, uz = vA[b, 0], vA[b, 1], vA[b, 2]
            else:
                cx, cy, cz = x[i, 0], x[i, 1], x[i, 2]
                ux, uy, uz = v[i, 0], v[i, 1], v[i, 2]
            _, _, _, _, pull, fx, fy, fz, smax, imax = segment_tension(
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
        im = h / mass[i]
        for a in range(3):
            va = v[i, a]
            v_prev[i, a] = va
            v[i, a] = va + im * F[i, a]
    stats[0] = smax
    stats[1] = imax
    return 2 if strain_guard(stats) else 0


@njit(cache=True)
def _run_tether_se(
    nsteps, h, mass, parent, l0, kk, dd, point_body, attach_B, inertia_B, wheel_tq_B, flags,
    x, v, q, L, hw, tr, tv, tq, tL, t_inertia, stats, W, WM,
):  # fmt: skip
    """``run_steps`` for a tether-only plant under symplectic Euler: one fused pass per
    step (``_tether_se_pass``) into a second buffer, swapped each step (no copies)."""
    P = x.shape[0]
    M = q.shape[0]
    F = np.zeros((P, 3))
    tau = np.zeros((M, 3))
    xa, va, xb, vb = x, v, np.empty_like(x), np.empty_like(v)
    in_state = True  # xa/va are the state's own arrays
    status = 0
    done = nsteps
    for step in range(nsteps):
        st, acc = _tether_se_pass(
            h, mass, parent, l0, kk, dd, point_body, attach_B, inertia_B, flags,
            xa, va, xb, vb, q, L, hw, F, tau, stats, W, WM,
        )  # fmt: skip
        if st != 0:
            stats[4] = stats[1]
            status, done = st, step
            break
        for b in range(M):
            for a in range(3):
                L[b, a] += h * tau[b, a]
                hw[b, a] += h * wheel_tq_B[b, a]
        _advance_bodies(h, q, L, hw, inertia_B, tr, tv, tq, tL, TARGET_NONE, t_inertia, W)
        xa, xb = xb, xa
        va, vb = vb, va
        in_state = not in_state
        if not math.isfinite(acc):
            status, done = 1, step + 1
            break
    if not in_state:
        x[:] = xa
        v[:] = va
    if status == 1:
        _finite_check(x, v, stats)
    return status, done


@njit(cache=True)
def _deriv(
    x, v, q, L, hw, tr, tv, tq, tL,
    mass, parent, l0, kk, dd, point_body, attach_B, inertia_B, thrust_B, torque_B,
    drag_factor, air_v, node_radius, tkind, t_mass, t_inertia, normals, offsets, verts, edges, tol,
    bradius, box_B, cparams, flags, n_e, in_c, n_em, in_cm, latch, ccache, update,
    F, tau, FT, tauT, stats, dq, dtq, W, WM,
):  # fmt: skip
    st = compute_forces(
        x, v, q, L, hw, tr, tv, tq, tL,
        mass, parent, l0, kk, dd, point_body, attach_B, inertia_B, thrust_B, torque_B,
        drag_factor, air_v, node_radius, tkind, t_inertia, normals, offsets, verts, edges, tol,
        bradius, box_B, cparams, flags, n_e, in_c, n_em, in_cm, latch, ccache, True, update,
        F, tau, FT, tauT, stats, W, WM,
    )  # fmt: skip
    for i in range(x.shape[0]):
        for a in range(3):
            F[i, a] /= mass[i]
    R = np.empty((3, 3))
    w_B = np.empty(3)
    w_I = np.empty(3)
    for b in range(q.shape[0]):
        body_rates(q[b], L[b], hw[b], inertia_B[b], R, w_B, w_I)
        _qdot(q[b], w_B, dq[b])
    if tkind != TARGET_NONE:
        body_rates(tq, tL, np.zeros(3), t_inertia, R, w_B, w_I)
        _qdot(tq, w_B, dtq)
        if tkind == TARGET_DYNAMIC:
            for a in range(3):
                FT[a] /= t_mass
        else:
            FT[:] = 0.0
            tauT[:] = 0.0
    return st


@njit(cache=True)
def _run_rk4(
    nsteps, h, mass, parent, l0, kk, dd, point_body, attach_B, inertia_B, thrust_B,
    torque_B, wheel_tq_B, drag_factor, air_v, node_radius, tkind, t_mass, t_inertia,
    normals, offsets, verts, edges, tol, bradius, box_B, cparams, flags,
    x, v, q, L, hw, tr, tv, tq, tL, n_e, in_c, n_em, in_cm, latch, ccache, stats,
):  # fmt: skip
    P = x.shape[0]
    M = q.shape[0]
    ks_x = np.zeros((4, P, 3))
    W = np.zeros((S.WORK_ROWS, 3))
    WM = np.zeros((3, M, 3))
    ks_v = np.zeros((4, P, 3))
    ks_q = np.zeros((4, M, 4))
    ks_L = np.zeros((4, M, 3))
    ks_tr = np.zeros((4, 3))
    ks_tv = np.zeros((4, 3))
    ks_tq = np.zeros((4, 4))
    ks_tL = np.zeros((4, 3))
    xs, vs_, qs, Ls, hs = x.copy(), v.copy(), q.copy(), L.copy(), hw.copy()
    trs, tvs, tqs, tLs = tr.copy(), tv.copy(), tq.copy(), tL.copy()
    weights = (1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0)
    frac = (0.0, 0.5, 0.5, 1.0)
    dynamic = tkind == TARGET_DYNAMIC
    for step in range(nsteps):
        for s in range(4):
            c = frac[s] * h
            if s == 0:
                xs[:] = x
                vs_[:] = v
                qs[:] = q
                Ls[:] = L
                hs[:] = hw
                trs[:] = tr
                tvs[:] = tv
                tqs[:] = tq
                tLs[:] = tL
            else:
                xs[:] = x + c * ks_x[s - 1]
                vs_[:] = v + c * ks_v[s - 1]
                qs[:] = q + c * ks_q[s - 1]
                Ls[:] = L + c * ks_L[s - 1]
                hs[:] = hw + c * wheel_tq_B
                trs[:] = tr + c * ks_tr[s - 1]
                tvs[:] = tv + c * ks_tv[s - 1]
                tqs[:] = tq + c * ks_tq[s - 1]
                tLs[:] = tL + c * ks_tL[s - 1]
                for b in range(M):
                    nq = math.sqrt(np.sum(qs[b] ** 2))
                    qs[b] /= nq
                nq = math.sqrt(np.sum(tqs**2))
                tqs /= nq
            st = _deriv(
                xs, vs_, qs, Ls, hs, trs, tvs, tqs, tLs,
                mass, parent, l0, kk, dd, point_body, attach_B, inertia_B, thrust_B, torque_B,
                drag_factor, air_v, node_radius, tkind, t_mass, t_inertia, normals, offsets,
                verts, edges, tol, bradius, box_B, cparams, flags, n_e, in_c, n_em, in_cm, latch,
                ccache, s == 0,
                ks_v[s], ks_L[s], ks_tv[s], ks_tL[s], stats, ks_q[s], ks_tq[s], W, WM,
            )  # fmt: skip
            if st != 0:
                if st == 2:
                    stats[4] = stats[1]
                return st, step
            ks_x[s][:] = vs_
            ks_tr[s][:] = tvs
        for s in range(4):
            wgt = weights[s] * h
            x += wgt * ks_x[s]
            v += wgt * ks_v[s]
            q += wgt * ks_q[s]
            L += wgt * ks_L[s]
            if tkind != TARGET_NONE:
                tr += wgt * ks_tr[s]
                tq += wgt * ks_tq[s]
                if dynamic:
                    tv += wgt * ks_tv[s]
                    tL += wgt * ks_tL[s]
        hw += h * wheel_tq_B
        for b in range(M):
            nq = math.sqrt(np.sum(q[b] ** 2))
            q[b] /= nq
        if tkind != TARGET_NONE:
            nq = math.sqrt(np.sum(tq**2))
            tq /= nq
        if _finite_check(x, v, stats):
            return 1, step + 1
    return 0, nsteps


@njit(cache=True)
def energy_terms(m, dat, out):
    """out = [kinetic (points), rotational (modules + target), tether elastic, contact
    elastic (Hertz potential K δ^{n+1}/(n+1)), target translational] in J.

    Wheel kinetic energy is not counted (the wheel inertia is not a scene parameter);
    rotational energy uses the body rate ω_B (which excludes the wheels).
    """
    mass, parent, l0, kk = m.mass, m.parent, m.l0, m.k
    point_body, attach_B, inertia_B = m.point_body, m.attach_B, m.inertia_B
    node_radius = m.node_radius
    tkind, t_mass, t_inertia = m.target_kind, m.target_mass, m.target_inertia
    normals, offsets, verts, edges, tol = m.normals, m.offsets, m.vertices, m.edges, m.contact_tol
    box_B, cparams, flags = m.box_B, m.contact, m.forces
    x, v, q, L, hw, tr, tv, tq = dat.x, dat.v, dat.q, dat.L, dat.hw, dat.tr, dat.tv, dat.tq
    tL = dat.tL
    n_e, in_c, n_em, in_cm, latch = dat.n_e, dat.in_c, dat.n_em, dat.in_cm, dat.latch
    P = x.shape[0]
    M = q.shape[0]
    N = P - M
    out[:] = 0.0
    for i in range(P):
        out[0] += 0.5 * mass[i] * (v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2)
    R = np.empty((3, 3))
    w_B = np.empty(3)
    w_I = np.empty(3)
    A = np.empty((M, 3))
    for b in range(M):
        body_rates(q[b], L[b], hw[b], inertia_B[b], R, w_B, w_I)
        for a in range(3):
            out[1] += 0.5 * inertia_B[b, a] * w_B[a] ** 2
            A[b, a] = x[N + b, a] + (
                R[a, 0] * attach_B[b, 0] + R[a, 1] * attach_B[b, 1] + R[a, 2] * attach_B[b, 2]
            )
    if flags.elastic:
        for i in range(1, P):
            p = parent[i]
            b = point_body[i]
            r = A[b] - x[p] if b >= 0 else x[i] - x[p]
            ln = math.sqrt(r[0] ** 2 + r[1] ** 2 + r[2] ** 2)
            if ln > l0[i]:
                out[2] += 0.5 * kk[i] * (ln - l0[i]) ** 2
    if tkind != TARGET_NONE:
        body_rates(tq, tL, np.zeros(3), t_inertia, R, w_B, w_I)
        for a in range(3):
            out[1] += 0.5 * t_inertia[a] * w_B[a] ** 2
        out[4] = 0.5 * t_mass * (tv[0] ** 2 + tv[1] ** 2 + tv[2] ** 2)
        expo = cparams.exponent
        pT = np.empty(3)
        if flags.contact:
            for i in range(N):
                if in_c[i] == 0:
                    continue
                d = x[i] - tr
                for a in range(3):
                    pT[a] = R[0, a] * d[0] + R[1, a] * d[1] + R[2, a] * d[2]
                delta, _, _, _ = contact_depth(
                    pT[0], pT[1], pT[2], node_radius, normals, offsets, verts, edges, tol,
                    n_e, in_c, i, False, False, offsets, offsets,
                )  # fmt: skip
                if delta > 0.0:
                    out[3] += cparams.node_stiffness * delta ** (expo + 1.0) / (expo + 1.0)
        if flags.module_contact:
            Rm = np.empty((3, 3))
            for b in range(M):
                quat_to_R(q[b], Rm)
                for j in range(box_B.shape[0]):
                    if in_cm[b, j] == 0:
                        continue
                    d = x[N + b] - tr + Rm @ box_B[j]
                    for a in range(3):
                        pT[a] = R[0, a] * d[0] + R[1, a] * d[1] + R[2, a] * d[2]
                    delta, _, _, _ = contact_depth(
                        pT[0], pT[1], pT[2], 0.0, normals, offsets, verts, edges, tol,
                        n_em[b], in_cm[b], j, False, False, offsets, offsets,
                    )  # fmt: skip
                    if delta > 0.0:
                        out[3] += cparams.module_stiffness * delta ** (expo + 1.0) / (expo + 1.0)
            rows = np.empty((verts.shape[0] + 2 * edges.shape[0], 7))
            Wf = np.empty((S.WORK_ROWS, 3))
            for b in range(M):
                quat_to_R(q[b], Rm)
                count = module_features_T(x, N, b, tr, R, Rm, box_B, verts, edges, rows, Wf)
                for r in range(count):
                    out[3] += cparams.module_stiffness * rows[r, 3] ** (expo + 1.0) / (expo + 1.0)
        if flags.grip:
            Rm = np.empty((3, 3))
            for b in range(M):
                if latch[b, 0] == 0.0:
                    continue
                quat_to_R(q[b], Rm)
                c = x[N + b] + Rm @ latch[b, 1:4]
                a_I = tr + R @ latch[b, 4:7]
                out[3] += 0.5 * cparams.grip_stiffness * np.sum((c - a_I) ** 2)
    return out
