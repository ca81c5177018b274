"""MuJoCo contact parameters matched to the scene's Hertz contact (same load, same depth).

MuJoCo's soft contact (one normal row, unconstrained acceleration a0 into the surface)
obeys ``a1 + d(r) (b v + k r) = (1 − d(r)) a0`` with the impedance ``d(r)`` of ``solimp``
= (dmin, dmax, width, midpoint, power) (d rises from dmin at r = 0 to dmax at r = width
along MuJoCo's polynomial sigmoid) and, for a direct ``solref = (−k0, −b0)``, k = k0 d(r) /
dmax² and b = b0 / dmax (measured: a point pressed by a constant load settles where
this says, to 1e-9). At rest (a1 = v = 0) under a load F on a point of mass m (a0 = F/m)
the depth r satisfies

    F = m k0 r · d(r)² / (dmax² (1 − d(r))).

Hertz gives ``F = K r^n`` (n = 3/2). ``match`` fits k and the five ``solimp`` numbers so
the two laws agree in log force over the depths of the loads ``loads_n`` (least squares
on 40 depths); ``fit_error`` is the largest relative force error left over that range
(the depth error is about 2/3 of it). The peer's test checks the fit in MuJoCo itself:
a point pressed on the target by a constant load settles at the Hertz depth.

Damping: MuJoCo's damping force is ``m d(r) b v``; ``b0`` is chosen so that it equals the
scene's ``d_c v`` at the geometric-mean depth of the range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

FIT_DEPTHS = 40


@dataclass(frozen=True)
class MatchedContact:
    """``solref`` (−k, −b) and ``solimp`` for one contacting point of mass ``mass_kg``
    against a rigid target; ``fit_error``: largest relative force error of the fit."""

    solref: tuple[float, float]
    solimp: tuple[float, float, float, float, float]
    mass_kg: float
    fit_error: float

    def static_force_n(self, depth_m: float | np.ndarray) -> np.ndarray:
        """The load (N) MuJoCo holds at rest at ``depth_m``: m k r d / (1 − d)."""
        r = np.asarray(depth_m, float)
        return _static_force(r, self.mass_kg, -self.solref[0], self.solimp)


def _static_force(r: np.ndarray, mass_kg: float, k0: float, solimp: tuple[float, ...]):
    d = impedance(r, *solimp)
    return mass_kg * k0 * r * d * d / (solimp[1] ** 2 * (1.0 - d))


def impedance(r: np.ndarray, dmin: float, dmax: float, width: float, mid: float, power: float):
    """MuJoCo's impedance d(r) (engine_core_constraint ``getimpedance``)."""
    x = np.clip(np.asarray(r, float) / width, 0.0, 1.0)
    if power == 1.0:
        y = x
    else:
        lower = x**power / mid ** (power - 1.0)
        upper = 1.0 - (1.0 - x) ** power / (1.0 - mid) ** (power - 1.0)
        y = np.where(x <= mid, lower, upper)
    return dmin + y * (dmax - dmin)


def hertz_depth_m(load_n: float | np.ndarray, stiffness: float, exponent: float = 1.5):
    """Depth (m) at which the Hertz force K δ^n equals ``load_n``."""
    return (np.asarray(load_n, float) / stiffness) ** (1.0 / exponent)


def match(
    stiffness: float,
    damping_n_s_m: float,
    mass_kg: float,
    loads_n: tuple[float, float],
    exponent: float = 1.5,
) -> MatchedContact:
    """solref/solimp whose static depth follows Hertz ``K δ^n`` over the loads (N)."""
    lo, hi = loads_n
    if not 0.0 < lo < hi:
        raise ValueError(f"loads must satisfy 0 < lo < hi, got {lo}, {hi}")
    r = np.geomspace(
        hertz_depth_m(lo, stiffness, exponent), hertz_depth_m(hi, stiffness, exponent), FIT_DEPTHS
    )
    target = np.log(stiffness * r**exponent)

    def residual(p: np.ndarray) -> np.ndarray:
        log_k, dmin, dmax, log_w, mid, power = p
        imp = (dmin, max(dmax, dmin), math.exp(log_w), mid, power)
        return np.log(_static_force(r, mass_kg, math.exp(log_k), imp)) - target

    k0 = stiffness * math.sqrt(r[-1]) / mass_kg
    p0 = np.array([math.log(k0), 0.01, 0.99, math.log(r[-1]), 0.1, 2.0])
    lower = [0.0, 1e-4, 1e-4, math.log(r[0] / 10), 1e-3, 1.0]
    upper = [80.0, 0.9999, 0.9999, math.log(r[-1] * 1e3), 0.999, 20.0]
    fit = least_squares(residual, p0, bounds=(lower, upper))
    log_k, dmin, dmax, log_w, mid, power = map(float, fit.x)
    solimp = (dmin, max(dmax, dmin), math.exp(log_w), mid, power)
    d_mid = float(impedance(np.array(math.sqrt(r[0] * r[-1])), *solimp))
    b0 = damping_n_s_m * solimp[1] / (mass_kg * d_mid)
    err = float(np.abs(np.expm1(residual(fit.x))).max())
    solref = (-math.exp(log_k), -b0)
    return MatchedContact(solref=solref, solimp=solimp, mass_kg=mass_kg, fit_error=err)
