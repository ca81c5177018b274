"""Environment seen by the modules in the scene frame ``I`` *(assumed models)*.

Geomagnetic field: an aligned dipole seen along a circular polar orbit, expressed in the
local orbital frame that the scene treats as inertial (DESIGN.md). With argument of
latitude u = u0 + n t (n the orbital rate), the field at the module is

    B_I(t) = B0 (R_E / r)^3 [cos u, 0, -2 sin u]            (tesla)

(x along-track, z radial-inward; the standard dipole-along-orbit form). The Sun is a fixed
unit vector in ``I`` (over a mission of hours the orbital frame's rotation is folded into
the field model only); no eclipse *(assumed)*.
"""

from __future__ import annotations

import math

import numpy as np

MU_EARTH = 3.986004418e14  # m^3/s^2
R_EARTH_M = 6_378_137.0
B0_T = 3.12e-5  # equatorial surface field of the dipole, T


class Environment:
    """Field and Sun at time ``t_s`` for an orbit of altitude ``altitude_m``."""

    def __init__(
        self,
        altitude_m: float = 500.0e3,
        u0_rad: float = 0.3,
        sun_I: tuple[float, float, float] = (0.6, 0.3, 0.74),
    ) -> None:
        if not 80.0e3 <= altitude_m <= 2.0e6:
            raise ValueError(f"altitude_m={altitude_m!r}: expected 80 km .. 2000 km")
        r = R_EARTH_M + altitude_m
        self.altitude_m = altitude_m
        self.n_radps = math.sqrt(MU_EARTH / r**3)
        self.b_scale_t = B0_T * (R_EARTH_M / r) ** 3
        self.u0 = u0_rad
        s = np.asarray(sun_I, dtype=float)
        self.sun_I = s / np.linalg.norm(s)

    def b_I_t(self, t_s: float) -> np.ndarray:
        """Geomagnetic field (3,), T, in ``I``."""
        u = self.u0 + self.n_radps * t_s
        return self.b_scale_t * np.array([math.cos(u), 0.0, -2.0 * math.sin(u)])
