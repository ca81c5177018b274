"""Anderson friction root solve for the IMEX contact update, with its constants hoisted.

Same algorithm and root choice as ``sim.physics.contact.forces.slip_speed_solve_kernel``
(continuation from the previous slip speed, geometric bracketing, safeguarded Newton);
the only difference is that the saturation speed ``s_sat`` (two ``pow`` calls) is computed
once per step by the caller (``saturation_speed``) instead of once per contact.
"""

from __future__ import annotations

from numba import njit

from sim.physics.contact.forces import _phi, _refine


@njit(cache=True)
def saturation_speed(prm):
    """Slip speed (m/s) above which φ = μd to double precision: exp(−(s/vs)^p) < 1e-17
    and tanh(kt s) == 1."""
    return max(prm.v_s * 39.2 ** (1.0 / prm.p), 19.1 / prm.k_t)


@njit(cache=True)
def slip_speed_solve(c, a, s_prev, prm, s_sat):
    """Solve s + a φ(s) = c for s in [0, c] (c ≥ 0, a ≥ 0), the root met first from
    s_prev (see ``slip_speed_solve_kernel``); ``s_sat = saturation_speed(prm)``."""
    if c <= 0.0 or a <= 0.0:
        return c
    s0 = min(max(s_prev, 0.0), c)
    cand = c - a * prm.mu_d
    if cand >= s_sat and s0 >= s_sat:
        return cand
    f0, _ = _phi(s0, a, c, prm)
    if f0 == 0.0:
        return s0
    s_lo = 0.25 / prm.k_t
    if f0 > 0.0:  # root below s0: phi(0) = -c < 0
        hi = s0
        lo = s0 * 0.5
        while True:
            if lo < s_lo:
                lo = 0.0
            flo, _ = _phi(lo, a, c, prm)
            if flo <= 0.0 or lo == 0.0:
                break
            hi = lo
            lo *= 0.5
        if flo == 0.0:
            return lo
        return _refine(lo, hi, flo, hi, a, c, prm)
    lo = s0
    flo = f0
    hi = max(2.0 * s0, s_lo)
    while True:
        if hi >= c:
            hi = c
        fhi, _ = _phi(hi, a, c, prm)
        if fhi >= 0.0 or hi == c:
            break
        lo = hi
        flo = fhi
        hi *= 2.0
    if fhi == 0.0:
        return hi
    return _refine(lo, hi, flo, lo, a, c, prm)
