"""Physical constants for the de-orbit analysis (SI units).

Earth is a sphere of radius :data:`R_EARTH_M` for altitude (``h = |r| - R_EARTH_M``)
everywhere in :mod:`sim.deorbit`, so the averaged and the propagated lifetimes measure
altitude the same way.
"""

from __future__ import annotations

#: Earth's gravitational parameter μ (m³/s²), EGM96 / WGS-84 value.
MU_EARTH_M3_S2 = 3.986004418e14
#: Earth's equatorial radius (m), WGS-84; used as the reference sphere for altitude.
R_EARTH_M = 6378.137e3
#: Second zonal harmonic J2 (dimensionless), EGM96.
J2_EARTH = 1.08262668e-3
#: Earth's rotation rate (rad/s), sidereal (IERS).
OMEGA_EARTH_RAD_S = 7.2921150e-5
#: Standard gravity g0 (m/s²), exact by definition (CGPM 1901).
G0_M_S2 = 9.80665
#: Julian year (s): 365.25 days.
YEAR_S = 365.25 * 86400.0
#: Re-entry altitude at which a lifetime ends (m), SPEC.md §4.
REENTRY_ALTITUDE_M = 100e3
