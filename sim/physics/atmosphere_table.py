"""Fallback thermospheric density table (used only if ``sim.deorbit.atmosphere`` is absent).

Piecewise-exponential densities at 100–1000 km for low / moderate / high solar activity,
rounded from the CIRA-72 / MSIS-class mean profiles (order-of-magnitude accuracy, enough
to estimate whether tether drag matters over a capture's seconds).
"""

from __future__ import annotations

import math

import numpy as np

_ALT_KM = np.array([100.0, 150.0, 200.0, 300.0, 400.0, 500.0, 600.0, 700.0, 800.0, 1000.0])
_RHO = {
    "low": [5.6e-7, 1.8e-9, 2.2e-10, 1.1e-11, 1.2e-12, 1.6e-13, 2.5e-14, 5.0e-15, 1.4e-15, 3e-16],
    "moderate": [
        5.6e-7,
        2.1e-9,
        2.8e-10,
        2.4e-11,
        3.7e-12,
        6.8e-13,
        1.4e-13,
        3.2e-14,
        9e-15,
        1.5e-15,
    ],
    "high": [5.6e-7, 2.5e-9, 3.8e-10, 4.8e-11, 9.5e-12, 2.3e-12, 6e-13, 1.8e-13, 5.8e-14, 8e-15],
}
_LOG_RHO = {name: np.log(rho) for name, rho in _RHO.items()}


def density(altitude_m: float, activity: str = "moderate") -> float:
    """Density (kg/m³) at ``altitude_m`` (100–1000 km), log-linear between table rows."""
    if activity not in _LOG_RHO:
        raise ValueError(f"activity: expected low/moderate/high, got {activity!r}")
    km = altitude_m / 1000.0
    if not 100.0 <= km <= 1000.0:
        raise ValueError(f"altitude_m: expected 100e3..1000e3 m, got {altitude_m}")
    return math.exp(float(np.interp(km, _ALT_KM, _LOG_RHO[activity])))
