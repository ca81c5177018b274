"""Drag-shield structural sizing (SPEC.md §4): load from the deceleration, plate bound.

Pressure from the deceleration. The study writes p = M_s·a / (g·A_ab). For that to be a
pressure, M_s must be a *weight* (N, mass × g — the textbook's lbf convention): then
M_s/g is the mass the shield decelerates, times a is the force, over the shield area
A_ab is a pressure (Pa). Read with M_s as a mass in kg it would have units of kg/m².
:func:`shield_pressure_from_weight_pa` is the printed form (weight in N);
:func:`shield_pressure_pa` the same thing from the mass, p = m a / A. The deceleration of a
body with ballistic coefficient b_c is a = ρ V² / (2 b_c) (:func:`drag_deceleration_m_s2`),
which makes p equal to the dynamic pressure ½ρV² times C_D times (m_s/m_total).

Structural bound. The study writes w_max = α q A⁴ / D_HP. With q a pressure (N/m²) and D
a bending stiffness (N·m) this is a length only if "A" is a *length* (the plate's span or
radius a, as in Kirchhoff plate theory: w = α q a⁴ / D); with A an area it would be m⁵.
So :func:`plate_max_deflection_m` takes the span in metres. D = E t³ / (12 (1 - ν²))
(:func:`flexural_rigidity_n_m`). α depends on the plate's shape and edge support, e.g.
α = 1/64 for a clamped circular plate of radius a and α = (5 + ν)/(64 (1 + ν)) simply
supported (Timoshenko & Woinowsky-Krieger, *Theory of Plates and Shells*, §62).
"""

from __future__ import annotations

import math

from sim.deorbit.constants import G0_M_S2

__all__ = [
    "ALPHA_CLAMPED_CIRCULAR",
    "alpha_simply_supported_circular",
    "drag_deceleration_m_s2",
    "flexural_rigidity_n_m",
    "plate_max_deflection_m",
    "shield_pressure_from_weight_pa",
    "shield_pressure_pa",
]

#: Centre-deflection coefficient of a clamped circular plate under uniform load (a = radius).
ALPHA_CLAMPED_CIRCULAR = 1.0 / 64.0


def _check(name: str, value: float, *, allow_zero: bool = False) -> float:
    v = float(value)
    ok = math.isfinite(v) and (v >= 0.0 if allow_zero else v > 0.0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {bound}, got {value!r}")
    return v


def alpha_simply_supported_circular(poisson_ratio: float) -> float:
    """α = (5 + ν) / (64 (1 + ν)) for a simply supported circular plate (a = radius)."""
    nu = float(poisson_ratio)
    if not (math.isfinite(nu) and -1.0 < nu < 0.5):
        raise ValueError(f"poisson_ratio must be in (-1, 0.5), got {poisson_ratio!r}")
    return (5.0 + nu) / (64.0 * (1.0 + nu))


def drag_deceleration_m_s2(
    density_kg_m3: float, speed_m_s: float, ballistic_coefficient: float
) -> float:
    """Drag deceleration a = ρ V² / (2 b_c) (m/s²) of a body with b_c = m/(C_D A)."""
    rho = _check("density_kg_m3", density_kg_m3, allow_zero=True)
    v = _check("speed_m_s", speed_m_s, allow_zero=True)
    bc = _check("ballistic_coefficient", ballistic_coefficient)
    return rho * v * v / (2.0 * bc)


def shield_pressure_from_weight_pa(
    shield_weight_n: float, deceleration_m_s2: float, area_m2: float, g_m_s2: float = G0_M_S2
) -> float:
    """The printed p = M_s a / (g A_ab) (Pa) with M_s the weight (N) of the decelerated mass."""
    w = _check("shield_weight_n", shield_weight_n, allow_zero=True)
    acc = _check("deceleration_m_s2", deceleration_m_s2, allow_zero=True)
    area = _check("area_m2", area_m2)
    g = _check("g_m_s2", g_m_s2)
    return w * acc / (g * area)


def shield_pressure_pa(mass_kg: float, deceleration_m_s2: float, area_m2: float) -> float:
    """Uniform pressure p = m a / A (Pa) that decelerates mass ``mass_kg`` over ``area_m2``."""
    m = _check("mass_kg", mass_kg, allow_zero=True)
    acc = _check("deceleration_m_s2", deceleration_m_s2, allow_zero=True)
    area = _check("area_m2", area_m2)
    return m * acc / area


def flexural_rigidity_n_m(
    youngs_modulus_pa: float, thickness_m: float, poisson_ratio: float
) -> float:
    """Plate bending stiffness D = E t³ / (12 (1 - ν²)) (N·m)."""
    e = _check("youngs_modulus_pa", youngs_modulus_pa)
    t = _check("thickness_m", thickness_m)
    nu = float(poisson_ratio)
    if not (math.isfinite(nu) and -1.0 < nu < 0.5):
        raise ValueError(f"poisson_ratio must be in (-1, 0.5), got {poisson_ratio!r}")
    return e * t**3 / (12.0 * (1.0 - nu * nu))


def plate_max_deflection_m(
    alpha: float, pressure_pa: float, span_m: float, flexural_rigidity: float
) -> float:
    """Kirchhoff-plate bound w_max = α q a⁴ / D (m), ``span_m`` a length (module docstring)."""
    al = _check("alpha", alpha)
    q = _check("pressure_pa", pressure_pa, allow_zero=True)
    a = _check("span_m", span_m)
    d = _check("flexural_rigidity", flexural_rigidity)
    return al * q * a**4 / d
