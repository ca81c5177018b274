"""Contact forces: Hertz normal force with damping, Anderson friction, implicit per-node update.

Conventions
-----------
* ``n`` is the unit contact normal from the target to the node (see ``queries``); the node's
  normal velocity ``v_n = v·n`` is positive when separating, so the penetration rate is
  ``delta_dot = -v_n``.
* Normal force (SPEC §3.2): ``f_N = max(0, K delta^n + d_c delta_dot)`` for ``delta > 0``, else 0.
  The clamp makes the total normal force push only: on fast separation the damping term may not
  pull the node back onto the surface.
* Friction (SPEC §3.3, Anderson et al.'s smooth Coulomb–Stribeck form) on slip speed ``v >= 0``:
  ``f_t = f_N (mu_d + (mu_s - mu_d) exp(-(v/v_s)^p)) tanh(k_t v)``, opposing the slip.
* Velocities are relative to the target's surface at the contact (the caller subtracts
  ``V_target + w × r`` for a moving target).

Implicit per-node update (the IMEX contact step)
------------------------------------------------
``implicit_contact_velocity_update`` takes the node velocity predicted with every other force
(``v_pred``) and returns the backward-Euler velocity with the contact force applied:

    m (v+ - v_pred) / dt = f_el n + d_c (-(v+ · n)) n  - f_t(|v+_t|, f_N+) t̂+,

``f_el = K delta^n`` evaluated explicitly at the step's position (symplectic-Euler style),
damping and friction implicitly. The normal part is linear and is solved exactly (with the
pull-free clamp as a complementarity case). For the tangential part, friction is collinear with
the slip, so ``v+_t = s · v*_t / |v*_t|`` with ``s`` in ``[0, |v*_t|]`` solving the scalar equation
``s + (dt f_N / m) g(s) = |v*_t|``, ``g(s) = mu(s) tanh(k_t s)``.

Order and stability: first order (backward Euler) in the contact forces. The update is
unconditionally stable for any dt: ``0 <= s <= |v*_t|`` so friction never reverses or increases
the slip (no chatter, however stiff ``k_t`` is), and the damped normal velocity lies between
``v_pred·n`` and the undamped value, so damping only removes energy. When the Stribeck drop makes
the scalar equation non-monotone (``dt f_N/m · max(-g') >= 1``, e.g. light tether nodes) it can
have up to three roots; the one nearest the slip speed at the start of the step (``v_prev``) is
taken — a sticking node stays stuck, a sliding one keeps sliding — found by scanning a grid on
the scales ``1/k_t`` and ``v_s`` and refining each sign change with safeguarded Newton.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from sim.physics.contact.params import ContactParams, validate_contact_params

_NEWTON_MAX_IT = 60


@njit(cache=True)
def hertz_normal_force_kernel(delta, delta_dot, K, n_exp, d_c):
    """Scalar ``max(0, K delta^n + d_c delta_dot)`` for delta > 0, else 0 (N)."""
    if delta <= 0.0:
        return 0.0
    f = K * delta**n_exp + d_c * delta_dot
    return f if f > 0.0 else 0.0


@njit(cache=True)
def friction_mu_kernel(v, mu_s, mu_d, v_s, p, k_t):
    """Effective coefficient ``g(v) = mu(v) tanh(k_t v)`` for slip speed v >= 0."""
    return (mu_d + (mu_s - mu_d) * math.exp(-((v / v_s) ** p))) * math.tanh(k_t * v)


@njit(cache=True)
def friction_mu_derivative_kernel(v, mu_s, mu_d, v_s, p, k_t):
    """``dg/dv`` (s/m) for slip speed v >= 0 — what a Jacobian-based implicit solver needs."""
    x = v / v_s
    ex = math.exp(-(x**p))
    mu = mu_d + (mu_s - mu_d) * ex
    dmu = 0.0 if v <= 0.0 else -(mu_s - mu_d) * ex * p * x ** (p - 1.0) / v_s
    th = math.tanh(k_t * v)
    return dmu * th + mu * k_t * (1.0 - th * th)


@njit(cache=True)
def _phi(s, a, c, prm):
    g = friction_mu_kernel(s, prm.mu_s, prm.mu_d, prm.v_s, prm.p, prm.k_t)
    dg = friction_mu_derivative_kernel(s, prm.mu_s, prm.mu_d, prm.v_s, prm.p, prm.k_t)
    return s + a * g - c, 1.0 + a * dg


@njit(cache=True)
def _refine(lo, hi, flo, a, c, prm):
    """Root of phi in [lo, hi] (phi(lo), phi(hi) of opposite signs): safeguarded Newton."""
    x = 0.5 * (lo + hi)
    for _ in range(_NEWTON_MAX_IT):
        f, df = _phi(x, a, c, prm)
        if f == 0.0:
            return x
        if (f < 0.0) == (flo < 0.0):
            lo = x
            flo = f
        else:
            hi = x
        xn = x - f / df if df != 0.0 else 0.5 * (lo + hi)
        if not (lo < xn < hi):
            xn = 0.5 * (lo + hi)
        if abs(xn - x) <= 1e-15 * max(c, 1e-300) or hi - lo <= 1e-15 * max(c, 1e-300):
            return xn
        x = xn
    return x


@njit(cache=True)
def slip_speed_solve_kernel(c, a, s_prev, prm):
    """Solve ``s + a g(s) = c`` for s in [0, c] (c >= 0, a >= 0); root nearest ``s_prev``."""
    if c <= 0.0 or a <= 0.0:
        return c
    # Unique root when a * max(-g') < 1 (g' >= -(mu_s-mu_d) p/v_s * max_x x^(p-1) e^(-x^p)).
    q = (prm.p - 1.0) / prm.p
    bound = (prm.mu_s - prm.mu_d) * prm.p / prm.v_s * (q**q) * math.exp(-q) if q > 0 else 0.0
    if prm.p < 1.0:
        bound = np.inf
    if a * bound < 1.0:
        f0, _ = _phi(0.0, a, c, prm)
        return _refine(0.0, c, f0, a, c, prm)
    grid = np.array(
        [
            0.0,
            0.5 / prm.k_t,
            1.0 / prm.k_t,
            2.0 / prm.k_t,
            4.0 / prm.k_t,
            0.25 * prm.v_s,
            0.5 * prm.v_s,
            0.75 * prm.v_s,
            prm.v_s,
            1.5 * prm.v_s,
            2.0 * prm.v_s,
            3.0 * prm.v_s,
            c,
        ]
    )
    grid = np.sort(grid)
    best = c
    best_gap = np.inf
    flo, _ = _phi(0.0, a, c, prm)
    lo = 0.0
    for k in range(1, grid.shape[0]):
        hi = grid[k]
        if hi > c:
            hi = c
        if hi <= lo:
            continue
        fhi, _ = _phi(hi, a, c, prm)
        if (flo < 0.0) != (fhi < 0.0) or fhi == 0.0:
            r = hi if fhi == 0.0 else _refine(lo, hi, flo, a, c, prm)
            gap = abs(r - s_prev)
            if gap < best_gap:
                best_gap = gap
                best = r
        lo = hi
        flo = fhi
        if lo >= c:
            break
    return best


@njit(cache=True)
def implicit_contact_update_kernel(
    v_pred, v_prev, normals, f_el, dt, mass, prm, out_v, out_f, out_fn
):
    """Backward-Euler contact velocity update for K contacts (see module docstring).

    v_pred, v_prev, normals: (K, 3); f_el, mass: (K,); writes out_v (K, 3) new velocity,
    out_f (K, 3) contact force on the node averaged over the step (N; the target receives
    -out_f), out_fn (K,) normal force magnitude (N).
    """
    for k in range(v_pred.shape[0]):
        nx, ny, nz = normals[k, 0], normals[k, 1], normals[k, 2]
        vx, vy, vz = v_pred[k, 0], v_pred[k, 1], v_pred[k, 2]
        vn = vx * nx + vy * ny + vz * nz
        h = dt / mass[k]
        vn_new = (vn + h * f_el[k]) / (1.0 + h * prm.d_c)
        fn = f_el[k] - prm.d_c * vn_new
        if fn <= 0.0:
            fn = 0.0
            vn_new = vn
        tx, ty, tz = vx - vn * nx, vy - vn * ny, vz - vn * nz
        c = math.sqrt(tx * tx + ty * ty + tz * tz)
        wx, wy, wz = v_prev[k, 0], v_prev[k, 1], v_prev[k, 2]
        wn = wx * nx + wy * ny + wz * nz
        s_prev = math.sqrt((wx - wn * nx) ** 2 + (wy - wn * ny) ** 2 + (wz - wn * nz) ** 2)
        s = slip_speed_solve_kernel(c, h * fn, s_prev, prm)
        ratio = s / c if c > 0.0 else 0.0
        out_v[k, 0] = vn_new * nx + ratio * tx
        out_v[k, 1] = vn_new * ny + ratio * ty
        out_v[k, 2] = vn_new * nz + ratio * tz
        for j in range(3):
            out_f[k, j] = (out_v[k, j] - v_pred[k, j]) / h
        out_fn[k] = fn


def hertz_normal_force(
    delta_m: ArrayLike, delta_dot_m_s: ArrayLike, params: ContactParams
) -> NDArray[np.float64]:
    """Normal force magnitudes (N), ``max(0, K delta^n + d_c delta_dot)`` where delta > 0."""
    d = np.asarray(delta_m, dtype=np.float64)
    dd = np.broadcast_to(np.asarray(delta_dot_m_s, dtype=np.float64), d.shape)
    pos = np.maximum(d, 0.0)
    f = params.K * pos**params.n + params.d_c * dd
    return np.where(d > 0.0, np.maximum(f, 0.0), 0.0)


def friction_force(
    f_normal_n: ArrayLike, v_slip_m_s: ArrayLike, params: ContactParams
) -> NDArray[np.float64]:
    """Explicit Anderson friction force vectors (K, 3), N, opposing the slip velocity (K, 3).

    The reference form of SPEC §3.3; stepping should use the implicit update instead.
    """
    fn = np.asarray(f_normal_n, dtype=np.float64)
    v = np.asarray(v_slip_m_s, dtype=np.float64)
    speed = np.linalg.norm(v, axis=-1)
    mu = params.mu_d + (params.mu_s - params.mu_d) * np.exp(-((speed / params.v_s) ** params.p))
    mag = fn * mu * np.tanh(params.k_t * speed)
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.where(speed[..., None] > 0.0, v / speed[..., None], 0.0)
    return -mag[..., None] * unit


def implicit_contact_velocity_update(
    v: ArrayLike,
    n: ArrayLike,
    f_N_elastic: ArrayLike,
    dt: float,
    m: ArrayLike,
    params: ContactParams,
    v_prev: ArrayLike | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Backward-Euler velocity update for contact damping + friction (module docstring).

    v (K, 3) m/s: velocity relative to the target surface, predicted with all non-contact
    forces; n (K, 3) unit normals (target → node); f_N_elastic (K,) N: ``K delta^n`` at the
    current position; dt s; m (K,) or scalar kg; v_prev (K, 3): relative velocity at the step
    start, used to pick the friction root (default ``v``).
    Returns ``(v_new (K, 3), f_contact (K, 3) N on the node, f_normal (K,) N)``.
    """
    prm = validate_contact_params(params)
    vp = np.ascontiguousarray(v, dtype=np.float64).reshape(-1, 3)
    k = vp.shape[0]
    nn = np.ascontiguousarray(n, dtype=np.float64).reshape(k, 3)
    fe = np.ascontiguousarray(np.broadcast_to(f_N_elastic, (k,)), dtype=np.float64)
    mm = np.ascontiguousarray(np.broadcast_to(m, (k,)), dtype=np.float64)
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt: expected a finite step > 0 s, got {dt!r}")
    if np.any(~(mm > 0)):
        raise ValueError(f"m: expected masses > 0 kg, got {mm[~(mm > 0)][:3]!r}")
    if np.any(fe < 0) or not np.all(np.isfinite(fe)):
        raise ValueError("f_N_elastic: expected finite forces >= 0 N")
    vq = vp if v_prev is None else np.ascontiguousarray(v_prev, dtype=np.float64).reshape(k, 3)
    out_v, out_f, out_fn = np.empty((k, 3)), np.empty((k, 3)), np.empty(k)
    implicit_contact_update_kernel(vp, vq, nn, fe, float(dt), mm, prm, out_v, out_f, out_fn)
    return out_v, out_f, out_fn
