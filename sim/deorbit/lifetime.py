"""Orbit-averaged drag decay of a circular orbit, and the sizing numbers built on it.

Per revolution (SPEC.md §4) a circular orbit of semi-major axis a loses

    Δa_rev = -2π ρ(a) a² / b_c,        b_c = m / (C_D A)  (ballistic coefficient, kg/m²)

and one revolution lasts P = 2π sqrt(a³/μ), so the averaged decay rate is

    da/dt = Δa_rev / P = -sqrt(μ a) ρ(a) / b_c.

The lifetime from altitude H to re-entry (h_e = 100 km) is t(H) = ∫_{h_e}^{H} da / |da/dt|
= b_c · τ(H) with τ(H) = ∫ da / (sqrt(μ a) ρ(a)) (s·m²/kg): **in a fixed atmosphere the
lifetime is exactly proportional to b_c**. So τ is integrated once per atmosphere on an
altitude grid (:class:`LifetimeTable`, 250 m steps from h_e to 2000 km; within each cell the
integrand is taken log-linear, which is exact for a piecewise-exponential density with nodes
on the grid, and the cell integral is done in closed form), and every (altitude, b_c) query
afterwards is an interpolation and a multiplication: a whole sweep costs microseconds.

Altitude is h = a - R_E over the sphere of :data:`~sim.deorbit.constants.R_EARTH_M`.

Required ballistic coefficient
-----------------------------
The study prints (SPEC.md §4, H and 10^5 in m)::

    b_c = (R_e + H)² (2R_e + H + 10^5)(H - 10^5) / ( 2π μ ρ (R_e + 10^5)² )

Its units: numerator L²·L·L = m⁴; denominator μ ρ L² = (m³/s²)(kg/m³)(m²) = kg·m²/s²; so the
printed b_c has units **m²·s²/kg** — not kg/m² (it is off by a factor with units of
m⁴·s²/kg², and it contains no time at all, so it cannot answer "within N years").
:func:`printed_required_bc` evaluates it only to demonstrate this (tests change the unit
system and watch it transform as m²s²/kg). The dimensionally correct replacement is
:func:`required_ballistic_coefficient_kg_m2`: the b_c that makes the lifetime from H equal to
a given time T in a stated atmosphere, b_c,req = T / τ(H) (kg/m²), by the exact
proportionality above. Any b_c at or below it re-enters within T.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim.deorbit.atmosphere import Atmosphere
from sim.deorbit.constants import MU_EARTH_M3_S2, R_EARTH_M, REENTRY_ALTITUDE_M, YEAR_S

__all__ = [
    "LifetimeTable",
    "ballistic_coefficient_kg_m2",
    "decay_rate_m_s",
    "lifetime_table",
    "orbital_lifetime_s",
    "orbital_period_s",
    "period_change_per_rev_s",
    "printed_required_bc",
    "required_ballistic_coefficient_kg_m2",
    "semi_major_axis_change_per_rev_m",
]

#: Top of the lifetime tables (m).
TABLE_TOP_M = 2000e3
#: Grid step of the lifetime tables (m).
TABLE_STEP_M = 250.0


def _positive(name: str, value: ArrayLike) -> NDArray[np.float64]:
    x = np.asarray(value, dtype=np.float64)
    bad = ~np.isfinite(x) | (x <= 0.0)
    if np.any(bad):
        raise ValueError(f"{name} must be finite and > 0, got {float(x[bad].flat[0])!r}")
    return x


def ballistic_coefficient_kg_m2(mass_kg: float, area_m2: float, drag_coefficient: float) -> float:
    """b_c = m / (C_D A) in kg/m²; each input must be finite and > 0 (ValueError names it)."""
    m = float(_positive("mass_kg", mass_kg))
    a = float(_positive("area_m2", area_m2))
    cd = float(_positive("drag_coefficient", drag_coefficient))
    denominator = cd * a
    bc = m / denominator if denominator > 0.0 else math.inf
    if not (math.isfinite(bc) and bc > 0.0):
        raise ValueError(
            f"b_c = mass_kg / (drag_coefficient * area_m2) is not a finite positive number "
            f"for mass_kg={mass_kg!r}, area_m2={area_m2!r}, drag_coefficient={drag_coefficient!r}"
        )
    return bc


def orbital_period_s(semi_major_axis_m: ArrayLike) -> NDArray[np.float64]:
    """Keplerian period P = 2π sqrt(a³/μ) (s)."""
    a = _positive("semi_major_axis_m", semi_major_axis_m)
    return 2.0 * np.pi * np.sqrt(a**3 / MU_EARTH_M3_S2)


def semi_major_axis_change_per_rev_m(
    semi_major_axis_m: ArrayLike, density_kg_m3: ArrayLike, ballistic_coefficient: ArrayLike
) -> NDArray[np.float64]:
    """Δa_rev = -2π ρ a² / b_c (m per revolution), SPEC.md §4."""
    a = _positive("semi_major_axis_m", semi_major_axis_m)
    rho = np.asarray(density_kg_m3, dtype=np.float64)
    bc = _positive("ballistic_coefficient", ballistic_coefficient)
    return -2.0 * np.pi * rho * a**2 / bc


def period_change_per_rev_s(
    semi_major_axis_m: ArrayLike, density_kg_m3: ArrayLike, ballistic_coefficient: ArrayLike
) -> NDArray[np.float64]:
    """ΔP_rev = -6π² (C_D A/m) ρ a² / V (s per revolution), V = sqrt(μ/a), SPEC.md §4.

    Equals dP/da · Δa_rev with P = 2π sqrt(a³/μ) (tests check the identity).
    """
    a = _positive("semi_major_axis_m", semi_major_axis_m)
    rho = np.asarray(density_kg_m3, dtype=np.float64)
    bc = _positive("ballistic_coefficient", ballistic_coefficient)
    v = np.sqrt(MU_EARTH_M3_S2 / a)
    return -6.0 * np.pi**2 * rho * a**2 / (bc * v)


def decay_rate_m_s(
    altitude_m: ArrayLike, ballistic_coefficient: ArrayLike, atmosphere: Atmosphere
) -> NDArray[np.float64]:
    """Orbit-averaged drag decay rate da/dt = -sqrt(μ a) ρ(a) / b_c (m/s, negative)."""
    h = np.asarray(altitude_m, dtype=np.float64)
    bc = _positive("ballistic_coefficient", ballistic_coefficient)
    a = R_EARTH_M + h
    return -np.sqrt(MU_EARTH_M3_S2 * a) * atmosphere.density(h) / bc


def _cell_integrals(grid_m: NDArray[np.float64], g: NDArray[np.float64]) -> NDArray[np.float64]:
    """∫ g over each grid cell with g log-linear inside the cell (exact closed form)."""
    dh = np.diff(grid_m)
    g0, g1 = g[:-1], g[1:]
    log_ratio = np.log(g1 / g0)
    small = np.abs(log_ratio) < 1e-8
    safe = np.where(small, 1.0, log_ratio)
    return np.where(small, dh * 0.5 * (g0 + g1), dh * (g1 - g0) / safe)


@dataclass(frozen=True, eq=False)
class LifetimeTable:
    """τ(h): lifetime per unit ballistic coefficient from altitude h to re-entry.

    Attributes:
        altitude_m: grid (m), shape (n,), from the re-entry altitude up.
        integrand_s_per_m: g(h) = |dt/da| per unit b_c = 1/(sqrt(μ a) ρ) on the grid.
        tau_s_m2_per_kg: cumulative τ at each grid altitude (s·m²/kg), τ[0] = 0.
        atmosphere: the model's :meth:`~sim.deorbit.atmosphere.Atmosphere.describe` dict.
    """

    altitude_m: NDArray[np.float64]
    integrand_s_per_m: NDArray[np.float64]
    tau_s_m2_per_kg: NDArray[np.float64]
    atmosphere: dict[str, object]

    @classmethod
    def from_integrand(
        cls, grid_m: NDArray[np.float64], g: NDArray[np.float64], atmosphere: dict[str, object]
    ) -> LifetimeTable:
        tau = np.concatenate([[0.0], np.cumsum(_cell_integrals(grid_m, g))])
        return cls(grid_m, g, tau, atmosphere)

    def tau(self, altitude_m: ArrayLike) -> NDArray[np.float64]:
        """τ(h) (s·m²/kg) at any altitudes in the table's range, exact between nodes."""
        h = np.asarray(altitude_m, dtype=np.float64)
        lo, hi = self.altitude_m[0], self.altitude_m[-1]
        bad = ~np.isfinite(h) | (h < lo) | (h > hi)
        if np.any(bad):
            raise ValueError(
                f"altitude must be within [{lo / 1e3:g}, {hi / 1e3:g}] km for a lifetime, "
                f"got {float(h[bad].flat[0]) / 1e3!r} km"
            )
        grid, g = self.altitude_m, self.integrand_s_per_m
        i = np.clip(np.searchsorted(grid, h, side="right") - 1, 0, len(grid) - 2)
        x = h - grid[i]
        k = np.log(g[i + 1] / g[i]) / (grid[i + 1] - grid[i])
        small = np.abs(k * x) < 1e-10
        ksafe = np.where(small, 1.0, k)
        partial = np.where(small, g[i] * x, g[i] * np.expm1(k * x) / ksafe)
        return self.tau_s_m2_per_kg[i] + partial


@functools.lru_cache(maxsize=32)
def lifetime_table(
    atmosphere: Atmosphere,
    reentry_altitude_m: float = REENTRY_ALTITUDE_M,
    top_m: float = TABLE_TOP_M,
    step_m: float = TABLE_STEP_M,
) -> LifetimeTable:
    """The τ table of ``atmosphere`` (built once per atmosphere and grid, then cached)."""
    if not (0.0 <= reentry_altitude_m < top_m) or step_m <= 0.0:
        raise ValueError(
            f"need 0 <= reentry_altitude_m < top_m and step_m > 0, got "
            f"{reentry_altitude_m!r}, {top_m!r}, {step_m!r}"
        )
    n = math.ceil((top_m - reentry_altitude_m) / step_m) + 1
    grid = np.linspace(reentry_altitude_m, top_m, n)
    g = 1.0 / (np.sqrt(MU_EARTH_M3_S2 * (R_EARTH_M + grid)) * atmosphere.density(grid))
    return LifetimeTable.from_integrand(grid, g, atmosphere.describe())


def orbital_lifetime_s(
    altitude_m: ArrayLike,
    ballistic_coefficient: ArrayLike,
    atmosphere: Atmosphere,
    reentry_altitude_m: float = REENTRY_ALTITUDE_M,
) -> NDArray[np.float64]:
    """Orbit-averaged lifetime (s) of a circular orbit from ``altitude_m`` to re-entry.

    Broadcasts altitude (m) against ballistic coefficient (kg/m²). Exactly b_c · τ(h).
    """
    bc = _positive("ballistic_coefficient", ballistic_coefficient)
    table = lifetime_table(atmosphere, float(reentry_altitude_m))
    return bc * table.tau(altitude_m)


def required_ballistic_coefficient_kg_m2(
    altitude_m: ArrayLike,
    lifetime_s: ArrayLike,
    atmosphere: Atmosphere,
    reentry_altitude_m: float = REENTRY_ALTITUDE_M,
) -> NDArray[np.float64]:
    """Largest b_c (kg/m²) that re-enters from ``altitude_m`` within ``lifetime_s`` (s).

    b_c,req = T / τ(H) in the stated atmosphere (module docstring): the dimensionally
    correct replacement for the printed formula of SPEC.md §4.
    """
    t = _positive("lifetime_s", lifetime_s)
    h = np.asarray(altitude_m, dtype=np.float64)
    if np.any(h <= reentry_altitude_m):
        raise ValueError(
            f"altitude_m must be above the re-entry altitude {reentry_altitude_m:g} m, "
            f"got {float(h[h <= reentry_altitude_m].flat[0])!r}"
        )
    return t / lifetime_table(atmosphere, float(reentry_altitude_m)).tau(h)


def printed_required_bc(
    altitude: float,
    density: float,
    earth_radius: float = R_EARTH_M,
    mu: float = MU_EARTH_M3_S2,
    reentry_altitude: float = REENTRY_ALTITUDE_M,
) -> float:
    """The study's printed "required b_c" formula, AS PRINTED — dimensionally wrong.

    (R_e + H)² (2R_e + H + h_e)(H - h_e) / (2π μ ρ (R_e + h_e)²), with all inputs in one
    consistent unit system; the result has units length²·time²/mass (m²s²/kg in SI), not
    kg/m². Kept only so the defect can be shown; use
    :func:`required_ballistic_coefficient_kg_m2`.
    """
    r_h = earth_radius + altitude
    r_e = earth_radius + reentry_altitude
    return (
        r_h**2
        * (2.0 * earth_radius + altitude + reentry_altitude)
        * (altitude - reentry_altitude)
        / (2.0 * math.pi * mu * density * r_e**2)
    )


def lifetime_years(
    altitude_m: ArrayLike, ballistic_coefficient: ArrayLike, atmosphere: Atmosphere
) -> NDArray[np.float64]:
    """:func:`orbital_lifetime_s` in Julian years."""
    return orbital_lifetime_s(altitude_m, ballistic_coefficient, atmosphere) / YEAR_S
