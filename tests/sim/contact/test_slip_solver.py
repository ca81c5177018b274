"""The implicit friction root solve (``slip_speed_solve_saturated``) against scipy's brentq.

The backward-Euler friction update solves phi(s) = s + a g(s) - c = 0 on [0, c], with the
Anderson coefficient g(s) = (mu_d + (mu_s - mu_d) exp(-(s/v_s)^p)) tanh(k_t s) (SPEC §3.3).
References: ``scipy.optimize.brentq`` (xtol 1e-15 c) on a bracket where the root is unique —
either proven unique (the solver's monotone cases) or checked unique on a dense grid — and the
continuation rule (the root is on the side of s_prev that phi(s_prev) points to). Tolerance
asserted: 2e-13 c (the solver stops when its step is below 1e-13 c).
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from sim.physics.contact.forces import (
    friction_constants,
    friction_mu_derivative_kernel,
    friction_mu_kernel,
    slip_speed_solve_kernel,
    slip_speed_solve_saturated,
)
from sim.physics.contact.params import ContactParams

TOL = 2e-13  # relative to c


def _params(draw) -> ContactParams:
    mu_d = draw(st.floats(0.05, 1.0))
    return ContactParams(
        mu_d=mu_d,
        mu_s=mu_d + draw(st.floats(0.0, 0.6)),
        v_s=10 ** draw(st.floats(-4.0, -1.0)),
        p=draw(st.sampled_from([1.0, 1.5, 2.0, 2.5])),
        k_t=10 ** draw(st.floats(2.0, 5.0)),
    )


@st.composite
def _cases(draw):
    prm = _params(draw)
    c = 10 ** draw(st.floats(-7.0, 1.0))
    a = 10 ** draw(st.floats(-7.0, 1.5))
    s_prev = c * draw(st.sampled_from([0.0, 1e-6, 0.1, 0.5, 0.9, 0.99, 1.0, 1.01, 3.0]))
    return prm, c, a, s_prev


def _phi(s: float, a: float, c: float, prm: ContactParams) -> float:
    return s + a * friction_mu_kernel(s, *prm[3:]) - c


def _phi_np(s: np.ndarray, a: float, c: float, prm: ContactParams) -> np.ndarray:
    """phi on an array, in numpy (the SPEC formula written out independently)."""
    mu = prm.mu_d + (prm.mu_s - prm.mu_d) * np.exp(-((s / prm.v_s) ** prm.p))
    return s + a * mu * np.tanh(prm.k_t * s) - c


def _grid_bracket(prm: ContactParams, c: float, a: float, s_prev: float) -> tuple[float, float]:
    """The bracket the continuation grid search selects (factor-2 grid from s0 in the
    direction phi(s0) points, down to 0 / up to c, from 0.25 / k_t) — the documented rule;
    the solver's rising shortcut (bracket [s0, min(s_inc, c)]) returns the same root."""
    s0 = min(max(s_prev, 0.0), c)
    s_lo = 0.25 / prm.k_t
    if _phi(s0, a, c, prm) > 0.0:
        hi, lo = s0, 0.5 * s0
        while True:
            lo = 0.0 if lo < s_lo else lo
            if _phi(lo, a, c, prm) <= 0.0 or lo == 0.0:
                return lo, hi
            hi, lo = lo, 0.5 * lo
    lo, hi = s0, max(2.0 * s0, s_lo)
    while True:
        hi = min(hi, c)
        if _phi(hi, a, c, prm) >= 0.0 or hi == c:
            return lo, hi
        lo, hi = hi, 2.0 * hi


@settings(max_examples=400, deadline=None)
@given(_cases())
def test_solver_matches_brentq_on_the_continuation_bracket(case) -> None:
    """Where the selected bracket holds exactly one sign change of phi on a 4001-point grid,
    the solver returns brentq's root in it to 2e-13 c; always: a root to 2e-13 c, in [0, c],
    on the side of s0 = clip(s_prev) that phi(s0) points to."""
    prm, c, a, s_prev = case
    s = slip_speed_solve_kernel(c, a, s_prev, prm)
    assert 0.0 <= s <= c
    eps = TOL * c
    s0 = min(max(s_prev, 0.0), c)
    f0 = _phi(s0, a, c, prm)
    if f0 > 0.0:
        assert s <= s0 + eps
    elif f0 < 0.0:
        assert s >= s0 - eps
    # a root within eps: phi changes sign across [s - eps, s + eps] (clipped to [0, c])
    lo_s, hi_s = max(s - eps, 0.0), min(s + eps, c)
    assert _phi(lo_s, a, c, prm) * _phi(hi_s, a, c, prm) <= 0.0
    lo, hi = _grid_bracket(prm, c, a, s_prev)
    grid = np.linspace(lo, hi, 4001)
    vals = _phi_np(grid, a, c, prm)
    if np.count_nonzero(np.diff(np.sign(vals)) != 0) == 1 and vals[0] * vals[-1] < 0.0:
        ref = brentq(_phi, lo, hi, args=(a, c, prm), xtol=1e-15 * c, rtol=1e-15)
        assert abs(s - ref) <= eps


@settings(max_examples=300, deadline=None)
@given(_cases())
def test_unique_root_cases_match_brentq_on_the_whole_interval(case) -> None:
    """a < a_mono (phi increasing on [0, c]): the root is brentq's on [0, c]; phi(s0) > 0 with
    s0 <= s_inc (phi increasing on [0, s0]): brentq's on [0, s0]; phi(s0) < 0 with s0 < s_inc
    and phi(top) > 0, top = min(s_inc, c) (phi increasing on [s0, top]): brentq's on
    [s0, top] wherever the factor-2 grid's bracket also holds that root. To 2e-13 c."""
    prm, c, a, s_prev = case
    s_sat, a_mono, s_inc = friction_constants(prm)
    s = slip_speed_solve_saturated(c, a, s_prev, prm, (s_sat, a_mono, s_inc))
    s0 = min(max(s_prev, 0.0), c)
    if a < a_mono:
        ref = brentq(_phi, 0.0, c, args=(a, c, prm), xtol=1e-15 * c, rtol=1e-15)
        assert abs(s - ref) <= TOL * c
    elif s0 <= s_inc and _phi(s0, a, c, prm) > 0.0:
        ref = brentq(_phi, 0.0, s0, args=(a, c, prm), xtol=1e-15 * c, rtol=1e-15)
        assert abs(s - ref) <= TOL * c
    elif s0 < s_inc and _phi(s0, a, c, prm) < 0.0 and _phi(min(s_inc, c), a, c, prm) > 0.0:
        top = min(s_inc, c)
        ref = brentq(_phi, s0, top, args=(a, c, prm), xtol=1e-15 * c, rtol=1e-15)
        g = max(2.0 * s0, 0.25 / prm.k_t)  # the grid's first point above the root
        while g < ref:
            g *= 2.0
        if min(g, c) <= top and abs(g - ref) > TOL * c:  # the grid's bracket holds it too
            assert abs(s - ref) <= TOL * c


@settings(max_examples=60, deadline=None)
@given(st.composite(lambda draw: _params(draw))())
def test_monotonicity_limits_hold(prm: ContactParams) -> None:
    """The solver's uniqueness proofs: on a dense grid, 1 + a_mono g'(s) > 0 for all s
    (phi increasing when a < a_mono) and g'(s) > 0 on [0, s_inc]; both checked against
    ``friction_mu_derivative_kernel`` (itself checked against finite differences)."""
    _, a_mono, s_inc = friction_constants(prm)
    top = max(20.0 * prm.v_s, 30.0 / prm.k_t)
    grid = np.concatenate([np.geomspace(1e-12 * top, top, 1500), np.linspace(0, top, 1500)])
    dg = np.array([friction_mu_derivative_kernel(x, *prm[3:]) for x in grid])  # 3000 calls
    if math.isfinite(a_mono):
        assert np.all(1.0 + a_mono * dg > 0.0)
    inc = grid[grid <= s_inc]
    dgi = np.array([friction_mu_derivative_kernel(x, *prm[3:]) for x in inc])
    assert np.all(dgi > 0.0)
