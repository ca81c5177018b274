"""Electrodynamic tether (EDT): Lorentz drag F = I L × B in a dipole geomagnetic field.

Field: a centred dipole aligned with the rotation axis, moment m = -M ẑ (pointing to
geographic south, so the field at the equator points north), with

    B(r) = μ0/(4π |r|³) · (3 (m·r̂) r̂ - m),    M = 7.71e22 A·m²

M from the IGRF-13 degree-1 coefficients for 2020.0 (g10 = -29404.8, g11 = -1450.9,
h11 = 4652.5 nT): B0 = sqrt(g10² + g11² + h11²) = 29.81 μT at the IGRF reference radius
6371.2 km, M = 4π a³ B0 / μ0. The 9.7° dipole tilt is neglected *(assumed: an untilted
dipole; it makes the orbit-averaged force exact, see below)*. Equatorial surface field
B_eq(r) = μ0 M / (4π r³).

Tether: length L (m) along the local vertical, carrying a constant mean current I (A)
*(assumed parameters: a bare tether's current is really set by electron collection and
the circuit; I is the orbit-mean value)*. The current flows along the motional EMF
(v_rel × B)·L, so the force always opposes the motion (a passive de-orbit tether).

Orbit average: with m ∥ ẑ and L ∥ r̂, F·v = -I L V (B·ĥ) and B·ĥ = B_eq(r) cos i is the
same all round a circular orbit of inclination i, so the averaged decay is exact:

    da/dt_EDT = 2 a² (F·v) / (μ m_sc) = -2 I L B_eq(a) |cos i| a^{3/2} / (m_sc sqrt(μ)).

The same force has an out-of-plane part, F·ĥ = I L B_eq sin i cos u (u the argument of
latitude), which turns the orbit plane: di/dt = r cos u F·ĥ / (m_sc sqrt(μ a)), averaged
⟨cos² u⟩ = 1/2. Divided by da/dt_EDT this gives di/da = -tan i / (4a), i.e.

    sin i · a^{1/4} = const       (the inclination grows as the orbit decays),

so cos i, and with it the EDT drag, weakens on the way down (at 51.6° from 700 km i gains
~1.6° by re-entry and the lifetime is ~2 % longer than with a frozen i; the propagation in
:mod:`sim.deorbit.propagate` confirms it). Atmospheric drag does not turn the plane (in a
non-rotating atmosphere), so the law holds with drag too.

It adds to the drag decay (a polar orbit gets nothing from an untilted dipole). The total
is not proportional to b_c and i(a) depends on the start, so a lifetime with a tether is one
quadrature of dt = da / |da/dt_drag + da/dt_EDT| per start altitude on a 250 m grid
(milliseconds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim.deorbit.atmosphere import Atmosphere
from sim.deorbit.constants import MU_EARTH_M3_S2, R_EARTH_M, REENTRY_ALTITUDE_M
from sim.deorbit.lifetime import TABLE_STEP_M, TABLE_TOP_M, LifetimeTable, decay_rate_m_s

__all__ = [
    "DIPOLE_MOMENT_A_M2",
    "ElectrodynamicTether",
    "dipole_field_t",
    "equatorial_field_t",
    "lifetime_with_tether_s",
]

#: Vacuum permeability μ0 (T·m/A), CODATA 2018.
MU0_T_M_A = 1.25663706212e-6
#: Geomagnetic dipole moment M (A·m²), from IGRF-13 for 2020.0 (module docstring).
DIPOLE_MOMENT_A_M2 = 7.71e22


def equatorial_field_t(radius_m: ArrayLike) -> NDArray[np.float64]:
    """Dipole field magnitude on the magnetic equator, μ0 M / (4π r³) (T)."""
    r = np.asarray(radius_m, dtype=np.float64)
    return MU0_T_M_A * DIPOLE_MOMENT_A_M2 / (4.0 * np.pi * r**3)


def dipole_field_t(r_i_m: ArrayLike) -> NDArray[np.float64]:
    """Dipole field B (T) at positions ``r_i_m`` (m), shape (..., 3), Earth-centred frame."""
    r = np.asarray(r_i_m, dtype=np.float64)
    norm = np.linalg.norm(r, axis=-1, keepdims=True)
    rhat = r / norm
    m = np.array([0.0, 0.0, -DIPOLE_MOMENT_A_M2])
    mdotr = rhat @ m
    return MU0_T_M_A / (4.0 * np.pi * norm**3) * (3.0 * mdotr[..., None] * rhat - m)


@dataclass(frozen=True, slots=True)
class ElectrodynamicTether:
    """A vertical current-carrying tether (module docstring).

    Attributes:
        length_m: tether length L (m), > 0.
        current_a: orbit-mean current I (A), ≥ 0.
    """

    length_m: float
    current_a: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.length_m) and self.length_m > 0.0):
            raise ValueError(f"length_m must be finite and > 0 m, got {self.length_m!r}")
        if not (math.isfinite(self.current_a) and self.current_a >= 0.0):
            raise ValueError(f"current_a must be finite and >= 0 A, got {self.current_a!r}")

    def force_n(
        self, r_i_m: tuple[float, float, float], v_rel_m_s: tuple[float, float, float]
    ) -> tuple[float, float, float]:
        """Lorentz force F = I L ŝ × B (N) on the tether at ``r_i_m`` (m).

        ŝ = ±r̂, the sign of the motional EMF (v_rel × B)·r̂, so F opposes the motion.
        Scalar ``math`` for speed inside an integrator.
        """
        x, y, z = r_i_m
        r2 = x * x + y * y + z * z
        r = math.sqrt(r2)
        ux, uy, uz = x / r, y / r, z / r
        k = MU0_T_M_A * DIPOLE_MOMENT_A_M2 / (4.0 * math.pi * r2 * r)
        # m = -M ẑ: B = k (ẑ - 3 (ẑ·r̂) r̂)
        bx, by, bz = -3.0 * k * uz * ux, -3.0 * k * uz * uy, k * (1.0 - 3.0 * uz * uz)
        vx, vy, vz = v_rel_m_s
        emf_sign = (vy * bz - vz * by) * ux + (vz * bx - vx * bz) * uy + (vx * by - vy * bx) * uz
        s = self.current_a * self.length_m * (1.0 if emf_sign >= 0.0 else -1.0)
        return (
            s * (uy * bz - uz * by),
            s * (uz * bx - ux * bz),
            s * (ux * by - uy * bx),
        )

    def decay_rate_m_s(
        self, altitude_m: ArrayLike, mass_kg: float, inclination_deg: ArrayLike
    ) -> NDArray[np.float64]:
        """Orbit-averaged da/dt from the tether alone (m/s, ≤ 0), module docstring.

        ``inclination_deg`` may be an array broadcasting with ``altitude_m``.
        """
        if not (math.isfinite(mass_kg) and mass_kg > 0.0):
            raise ValueError(f"mass_kg must be finite and > 0 kg, got {mass_kg!r}")
        a = R_EARTH_M + np.asarray(altitude_m, dtype=np.float64)
        cos_i = np.abs(np.cos(np.radians(np.asarray(inclination_deg, dtype=np.float64))))
        return (
            -2.0
            * self.current_a
            * self.length_m
            * equatorial_field_t(a)
            * cos_i
            * a**1.5
            / (mass_kg * math.sqrt(MU_EARTH_M3_S2))
        )

    @staticmethod
    def inclination_deg(
        altitude_m: ArrayLike, start_altitude_m: float, start_inclination_deg: float
    ) -> NDArray[np.float64]:
        """Inclination (deg) after EDT decay to ``altitude_m``: sin i a^{1/4} = const.

        Folded about 90° (prograde stays < 90°, retrograde > 90°), capped at polar.
        """
        a = R_EARTH_M + np.asarray(altitude_m, dtype=np.float64)
        a0 = R_EARTH_M + start_altitude_m
        i0 = math.radians(start_inclination_deg)
        s = np.minimum(1.0, abs(math.sin(i0)) * (a0 / a) ** 0.25)
        i = np.degrees(np.arcsin(s))
        return i if math.cos(i0) >= 0.0 else 180.0 - i

    def emf_v(self, altitude_m: ArrayLike, inclination_deg: float) -> NDArray[np.float64]:
        """Orbit-mean motional EMF V·B·L (V) along the tether (inertial speed, for scale)."""
        a = R_EARTH_M + np.asarray(altitude_m, dtype=np.float64)
        cos_i = abs(math.cos(math.radians(inclination_deg)))
        return np.sqrt(MU_EARTH_M3_S2 / a) * equatorial_field_t(a) * cos_i * self.length_m


def lifetime_with_tether_s(
    altitude_m: ArrayLike,
    ballistic_coefficient: float,
    mass_kg: float,
    atmosphere: Atmosphere,
    tether: ElectrodynamicTether | None,
    inclination_deg: float = 0.0,
    reentry_altitude_m: float = REENTRY_ALTITUDE_M,
) -> NDArray[np.float64]:
    """Orbit-averaged lifetime (s) with drag plus, if given, the tether's Lorentz drag.

    ``inclination_deg`` is the start inclination; it evolves as sin i a^{1/4} = const.
    Altitudes (m) any shape; each is one quadrature on a 250 m grid.
    """
    h = np.asarray(altitude_m, dtype=np.float64)
    if np.any(~np.isfinite(h) | (h <= reentry_altitude_m) | (h > TABLE_TOP_M)):
        raise ValueError(
            f"altitude must be in ({reentry_altitude_m / 1e3:g}, {TABLE_TOP_M / 1e3:g}] km, "
            f"got {h.ravel().tolist()!r} m"
        )
    out = np.empty(h.shape)
    for index, h0 in np.ndenumerate(h):
        n = math.ceil((h0 - reentry_altitude_m) / TABLE_STEP_M) + 1
        grid = np.linspace(reentry_altitude_m, h0, max(n, 2))
        rate = decay_rate_m_s(grid, ballistic_coefficient, atmosphere)
        if tether is not None:
            inc = ElectrodynamicTether.inclination_deg(grid, float(h0), inclination_deg)
            rate = rate + tether.decay_rate_m_s(grid, mass_kg, inc)
        table = LifetimeTable.from_integrand(grid, -1.0 / rate, atmosphere.describe())
        out[index] = table.tau_s_m2_per_kg[-1]
    return out
