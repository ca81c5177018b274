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
have up to three roots; the one reached by continuation from the slip speed at the start of
the step (``v_prev``) is taken — a sticking node stays stuck, a sliding one keeps sliding (see
``slip_speed_solve_kernel``; two roots closer than a factor 2 apart, i.e. near a fold, may be
stepped over). Cost: closed form on the saturated sliding branch, a few Newton steps otherwise.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from sim.physics.contact.params import ContactParams, validate_contact_params

_NEWTON_MAX_IT = 60


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def _phi3(s, a, c, prm):
    """phi(s) = s + a g(s) - c, phi'(s) and phi''(s) (s >= 0), g and its derivatives fused.

    Two transcendental calls at most: exp(-x^p) (skipped where x^p > 39.2: there
    (mu_s - mu_d) exp(-x^p) < 1e-17 is below half an ulp of mu_d, so mu == mu_d to double
    precision — only the derivatives, which steer the iteration, drop terms of that size)
    and tanh(k_t s) = -em / (2 + em) with em = expm1(-2 k_t s), accurate to a few ulp for
    every s (no cancellation near 0), cheaper than libm tanh, and exactly 1 above k_t s = 19.1
    (tanh(19.1) rounds to 1).

    With x = s / v_s, X = x^p, E = exp(-X), D = mu_s - mu_d: mu = mu_d + D E,
    mu' = -D p E X / s, mu'' = D p E X (p X - (p - 1)) / s^2, and with T = tanh(k_t s),
    S = 1 - T^2: g' = mu' T + mu k_t S, g'' = mu'' T + 2 k_t S (mu' - k_t mu T).
    """
    drop = prm.mu_s - prm.mu_d
    x = s / prm.v_s
    xp = x * x if prm.p == 2.0 else x**prm.p
    de = drop * math.exp(-xp) if xp < 39.2 else 0.0
    mu = prm.mu_d + de
    y = prm.k_t * s
    if y < 19.1:
        em = math.expm1(-2.0 * y)
        th = -em / (2.0 + em)
        sech2 = 1.0 - th * th
    else:
        th = 1.0
        sech2 = 0.0
    if prm.p == 2.0:  # the SPEC's exponent: q = 2 x / v_s, no division by s
        q = 2.0 * x / prm.v_s
        dmu = -de * q
        d2mu = -de * (2.0 / (prm.v_s * prm.v_s)) * (1.0 - 2.0 * xp)
    elif s > 0.0:
        q = prm.p * xp / s
        dmu = -de * q
        d2mu = de * q * (prm.p * xp - (prm.p - 1.0)) / s
    else:
        dmu = 0.0
        d2mu = 0.0
    k = prm.k_t
    dg = dmu * th + mu * k * sech2
    d2g = d2mu * th + 2.0 * k * sech2 * (dmu - k * mu * th)
    return s + a * mu * th - c, 1.0 + a * dg, a * d2g


@njit(cache=True, inline="always")
def _phi(s, a, c, prm):
    """phi(s) = s + a g(s) - c and phi'(s) (``_phi3`` without the second derivative)."""
    f, df, _ = _phi3(s, a, c, prm)
    return f, df


@njit(cache=True)
def _refine(lo, hi, flo, x, f, df, d2, a, c, prm, halley):
    """Root of phi in [lo, hi] (phi(lo) = flo and phi(hi) of opposite signs), from x where
    phi(x) = f, phi'(x) = df and phi''(x) = d2 are already known: safeguarded Newton, or
    with ``halley`` Halley's iteration (Newton's step corrected by phi''; cubic convergence,
    so typically one evaluation fewer from a start within a few per cent — used only where
    the root in the bracket is unique, so the iteration cannot change which root is found),
    the bracket kept up to date from every sign, bisection whenever a step leaves it. Stops
    when the step or the bracket is below 1e-13 c (absolute)."""
    tol = 1e-13 * c
    for _ in range(_NEWTON_MAX_IT):
        if f == 0.0:
            return x
        if (f < 0.0) == (flo < 0.0):
            lo = x
            flo = f
        else:
            hi = x
        if df > 0.0:
            # Halley x - 2 f f' / (2 f'^2 - f f''), one division; Newton if that is wild
            den = 2.0 * df * df - f * d2 if halley else 0.0
            xn = x - 2.0 * f * df / den if den > df * df else x - f / df
        else:
            xn = 0.5 * (lo + hi)
        if not (lo < xn < hi):
            xn = 0.5 * (lo + hi)
        if abs(xn - x) <= tol or hi - lo <= tol:
            return xn
        x = xn
        f, df, d2 = _phi3(x, a, c, prm)
    return x


@njit(cache=True)
def saturation_speed(prm):
    """Slip speed (m/s) above which g = mu_d to double precision: exp(-(s/v_s)^p) < 1e-17
    and tanh(k_t s) == 1.0. Constant per parameter set: hoist it out of per-contact loops
    and call ``slip_speed_solve_saturated``."""
    return max(prm.v_s * 39.2 ** (1.0 / prm.p), 19.1 / prm.k_t)


@njit(cache=True)
def _stribeck_slope_peak(p):
    """max over x >= 0 of p x^(p-1) exp(-x^p) (p >= 1): at x^p = (p-1)/p, value
    p ((p-1)/p)^((p-1)/p) e^(-(p-1)/p); 1 at x = 0 for p = 1. The Stribeck term's steepest
    slope is (mu_s - mu_d) / v_s times this."""
    if p == 1.0:
        return 1.0
    e = (p - 1.0) / p
    return p * e**e * math.exp(-e)


@njit(cache=True)
def monotone_limit(prm):
    """Largest ``a`` (s) for which phi(s) = s + a g(s) - c is strictly increasing for every
    c: 1 / max_s(-mu'(s)), since -g' = -mu' tanh(k_t s) - mu k_t sech^2(k_t s) <= -mu'.

    -mu'(s) = (mu_s - mu_d) / v_s * p x^(p-1) exp(-x^p), x = s / v_s, peaks at x^p = (p-1)/p
    (p > 1) with value p ((p-1)/p)^((p-1)/p) e^(-(p-1)/p); for p <= 1 it is unbounded (p < 1)
    or peaks at x = 0 with value 1 (p = 1). Below this ``a`` the implicit friction equation
    has exactly one root in [0, c]. Returns 0 when p < 1, inf when mu_s == mu_d. Constant per
    parameter set: hoist it like ``saturation_speed``.
    """
    drop = prm.mu_s - prm.mu_d
    if drop <= 0.0:
        return np.inf
    if prm.p < 1.0:
        return 0.0
    peak = _stribeck_slope_peak(prm.p)
    # 1e-12 relative margin: round-off in peak must not admit a barely non-monotone case
    return (1.0 - 1e-12) * prm.v_s / (drop * peak)


@njit(cache=True)
def increasing_limit(prm):
    """Slip speed S (m/s) below which g(s) = mu(s) tanh(k_t s) is strictly increasing, so
    phi(s) = s + a g(s) - c is increasing on [0, S] for EVERY a >= 0 (0 if none is shown).

    Sufficient condition on [0, S]: g' = mu' tanh + mu k_t sech^2 >= mu_d k_t sech^2(k_t S)
    - (mu_s - mu_d)/v_s * B(S) > 0, with B(S) >= p x^(p-1) exp(-x^p) on [0, S/v_s] (p x^(p-1)
    at X = S/v_s, capped by its peak; p >= 1). Found by bisection (constant per parameter
    set: hoist it, see ``friction_constants``).
    """
    drop = prm.mu_s - prm.mu_d
    if prm.mu_d <= 0.0 or prm.p < 1.0:
        return 0.0
    peak = _stribeck_slope_peak(prm.p)
    lo = 0.0
    hi = 10.0 / prm.k_t  # sech^2(10) = 8e-9: beyond, g' is no longer resolved in double
    for _ in range(60):
        S = 0.5 * (lo + hi)
        X = S / prm.v_s
        bound = min(prm.p * X ** (prm.p - 1.0), peak)
        ch = math.cosh(prm.k_t * S)
        if prm.mu_d * prm.k_t / (ch * ch) > drop / prm.v_s * bound * (1.0 + 1e-9):
            lo = S
        else:
            hi = S
    return lo


@njit(cache=True)
def friction_constants(prm):
    """(s_sat, a_mono, s_inc) = (``saturation_speed``, ``monotone_limit``,
    ``increasing_limit``) of one parameter set — what ``slip_speed_solve_saturated`` takes."""
    return saturation_speed(prm), monotone_limit(prm), increasing_limit(prm)


@njit(cache=True)
def slip_speed_solve_kernel(c, a, s_prev, prm):
    """``slip_speed_solve_saturated`` with its constants computed here."""
    return slip_speed_solve_saturated(c, a, s_prev, prm, friction_constants(prm))


@njit(cache=True)
def slip_speed_solve_saturated(c, a, s_prev, prm, fc):
    """Solve ``s + a g(s) = c`` for s in [0, c] (c >= 0, a >= 0) by continuation from s_prev;
    ``fc = friction_constants(prm)`` = (s_sat, a_mono, s_inc).

    Starting at s0 = clip(s_prev, 0, c), the sign of phi(s0) says which way the slip speed
    moves (phi > 0: friction wins, the speed falls; phi < 0: it rises); the first root met
    that way is taken — the root nearest the previous slip speed on its side. Brackets are
    found on a geometric grid (factor 2, from 0.25/k_t), then refined by safeguarded Newton.
    Exact closed form on the saturated branch, where g is mu_d to double precision.

    Where the root sought is provably the only one in an interval, the grid search is
    skipped and safeguarded Newton runs from s0 itself (s_prev is usually within a few per
    cent of the root) — the same root, to the same 1e-13 c tolerance, in fewer evaluations:
    ``a < a_mono``: phi is increasing on [0, c] (phi' >= 1 - a / a_mono > 0), bracket [0, c];
    phi(s0) > 0 with s0 <= s_inc: phi is increasing on [0, s0] (g' > 0 there), bracket
    [0, s0]; phi(s0) < 0 with s0 < s_inc and phi(top) > 0, top = min(s_inc, c) (one
    evaluation to certify it): phi is increasing on [s0, top], so its one root there is the
    first one above s0, bracket [s0, top] — kept where the grid search's own bracket would
    have held that root (its first point above the root is at most top), so the same root
    is returned as without the shortcut. Otherwise (the Stribeck drop can fold phi) the
    grid search runs as above.
    """
    if c <= 0.0 or a <= 0.0:
        return c
    s_sat, a_mono, s_inc = fc
    s0 = min(max(s_prev, 0.0), c)
    # saturated branch (above s_sat): g is mu_d in double precision, a closed form
    cand = c - a * prm.mu_d
    if cand >= s_sat and s0 >= s_sat:
        return cand
    f0, d0, e0 = _phi3(s0, a, c, prm)
    if f0 == 0.0:
        return s0
    if a < a_mono:  # unique root in [0, c]
        if f0 > 0.0:
            return _refine(0.0, s0, -c, s0, f0, d0, e0, a, c, prm, True)
        return _refine(s0, c, f0, s0, f0, d0, e0, a, c, prm, True)
    if f0 > 0.0 and s0 <= s_inc:  # unique root in [0, s0]
        return _refine(0.0, s0, -c, s0, f0, d0, e0, a, c, prm, True)
    s_lo = 0.25 / prm.k_t
    if f0 < 0.0 and s0 < s_inc:  # rising: unique root in [s0, top] if phi(top) > 0
        top = min(s_inc, c)
        ft, _, _ = _phi3(top, a, c, prm)
        if ft > 0.0:
            r = _refine(s0, top, f0, s0, f0, d0, e0, a, c, prm, True)
            # the grid search's bracket holds r too iff its first point above r is at most
            # top (phi >= 0 there, every earlier point below r): then it is the same root;
            # else the grid may step over it (a fold near s_inc) and is run as before
            g = max(2.0 * s0, s_lo)
            while g < r:
                g *= 2.0
            if min(g, c) <= top:
                return r
    if f0 > 0.0:  # root below s0: phi(0) = -c < 0
        hi = s0
        fhi, dhi, ehi = f0, d0, e0
        lo = s0 * 0.5
        while True:
            if lo < s_lo:
                lo = 0.0
            flo, dlo, elo = _phi3(lo, a, c, prm)
            if flo <= 0.0 or lo == 0.0:
                break
            hi = lo
            fhi, dhi, ehi = flo, dlo, elo
            lo *= 0.5
        if flo == 0.0:
            return lo
        return _refine(lo, hi, flo, hi, fhi, dhi, ehi, a, c, prm, False)
    # root above s0: phi(c) = a g(c) > 0
    lo = s0
    flo, dlo, elo = f0, d0, e0
    hi = max(2.0 * s0, s_lo)
    while True:
        if hi >= c:
            hi = c
        fhi, dhi, ehi = _phi3(hi, a, c, prm)
        if fhi >= 0.0 or hi == c:
            break
        lo = hi
        flo, dlo, elo = fhi, dhi, ehi
        hi *= 2.0
    if fhi == 0.0:
        return hi
    return _refine(lo, hi, flo, lo, flo, dlo, elo, a, c, prm, False)


@njit(cache=True)
def implicit_contact_one(vx, vy, vz, wx, wy, wz, nx, ny, nz, f_el, dt, mass, prm):
    """One node of ``implicit_contact_update_kernel``: predicted relative velocity v, start-of-
    step relative velocity w, unit normal n. Returns (new vx, vy, vz, f_N)."""
    vn = vx * nx + vy * ny + vz * nz
    h = dt / mass
    vn_new = (vn + h * f_el) / (1.0 + h * prm.d_c)
    fn = f_el - prm.d_c * vn_new
    if fn <= 0.0:
        fn = 0.0
        vn_new = vn
    tx, ty, tz = vx - vn * nx, vy - vn * ny, vz - vn * nz
    c = math.sqrt(tx * tx + ty * ty + tz * tz)
    wn = wx * nx + wy * ny + wz * nz
    s_prev = math.sqrt((wx - wn * nx) ** 2 + (wy - wn * ny) ** 2 + (wz - wn * nz) ** 2)
    s = slip_speed_solve_kernel(c, h * fn, s_prev, prm)
    ratio = s / c if c > 0.0 else 0.0
    return vn_new * nx + ratio * tx, vn_new * ny + ratio * ty, vn_new * nz + ratio * tz, fn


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
        ux, uy, uz, fn = implicit_contact_one(
            v_pred[k, 0], v_pred[k, 1], v_pred[k, 2],
            v_prev[k, 0], v_prev[k, 1], v_prev[k, 2],
            normals[k, 0], normals[k, 1], normals[k, 2],
            f_el[k], dt, mass[k], prm,
        )  # fmt: skip
        out_v[k, 0], out_v[k, 1], out_v[k, 2] = ux, uy, uz
        h = dt / mass[k]
        for j in range(3):
            out_f[k, j] = (out_v[k, j] - v_pred[k, j]) / h
        out_fn[k] = fn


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
