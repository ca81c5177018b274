"""Reference lifetime: direct numerical propagation of the Cartesian state (scipy).

Equations of motion in an Earth-centred inertial frame (r_I, v_I in m, m/s)::

    a = -μ r/|r|³                                  two-body
        + a_J2(r)                                  optional, zonal J2
        - ½ ρ(h) |v_rel| v_rel / b_c               drag, v_rel = v - ω_E ẑ × r if the
                                                   atmosphere co-rotates, else v
        + F_EDT(r, v) / m                          optional electrodynamic tether

with h = |r| - R_E over the same reference sphere as the averaged model, integrated with
``scipy.integrate.solve_ivp`` (DOP853, tight rtol) until h falls to the re-entry altitude
(a terminal event). No averaging, no small-eccentricity assumption: it is the check on
:mod:`sim.deorbit.lifetime`.

The start is a circular orbit at altitude H in an orbit plane of inclination i:
r = (R_E + H) x̂, v = sqrt(μ/(R_E+H)) (cos i ŷ + sin i ẑ). Without J2 the osculating and
mean semi-major axes coincide, so both methods start from the same a. With J2 the start is
moved to the *mean* orbit (a numerical osculating→mean treatment, :func:`_j2_mean_start`):
the speed is the orbit-averaged circular speed v² = μ/r (1 + 3/2 J2 (R_E/r)² (1 - 3/2 sin² i))
and the start radius is corrected until one drag-free J2 orbit has time-mean radius R_E + H.
A plain two-body circular start would leave the orbit ~10 km lower on average at 400 km and
cut the lifetime by ~15 %. J2's short-periodic oscillations (a few km) remain, so use J2 to
see its effect, not for the 1 % comparison.

Speed: the density inside the right-hand side is a scalar lookup in a table of ln ρ on a
100 m grid sampled from the atmosphere once (:class:`ScalarDensity`). Every model of
:mod:`sim.deorbit.atmosphere` is piecewise log-linear with nodes on that grid (the
Vallado bands start on whole 5 km, the MSIS table every 2 km), so the lookup reproduces
the atmosphere exactly; the right-hand side is plain ``math`` on floats.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from sim.deorbit.atmosphere import Atmosphere
from sim.deorbit.constants import (
    J2_EARTH,
    MU_EARTH_M3_S2,
    OMEGA_EARTH_RAD_S,
    R_EARTH_M,
    REENTRY_ALTITUDE_M,
)
from sim.deorbit.tether import ElectrodynamicTether

__all__ = ["PropagationResult", "ScalarDensity", "equations_of_motion", "propagate_lifetime"]


class ScalarDensity:
    """Fast scalar ρ(h) from a table of ln ρ every ``step_m`` from 0 to ``top_m`` (m)."""

    def __init__(self, atmosphere: Atmosphere, top_m: float = 2000e3, step_m: float = 100.0):
        grid = np.arange(0.0, top_m + step_m / 2, step_m)
        self.step_m = step_m
        self.log_rho = [float(x) for x in np.log(atmosphere.density(grid))]
        self.n = len(self.log_rho)

    def __call__(self, h_m: float) -> float:
        x = h_m / self.step_m
        i = int(x)
        if i < 0:
            i = 0
        elif i > self.n - 2:
            i = self.n - 2
        f = x - i
        return math.exp(self.log_rho[i] + f * (self.log_rho[i + 1] - self.log_rho[i]))


def equations_of_motion(
    ballistic_coefficient: float,
    density: Callable[[float], float],
    *,
    j2: bool = False,
    corotating: bool = False,
    tether: ElectrodynamicTether | None = None,
    mass_kg: float | None = None,
    counter: list[int] | None = None,
) -> Callable[[float, np.ndarray], list[float]]:
    """The right-hand side f(t, y) -> dy/dt of the module docstring, y = (r_I, v_I) (m, m/s).

    ``density(h_m) -> kg/m³`` is a scalar density lookup (a :class:`ScalarDensity`).

    ``counter[0]`` (if given) counts evaluations.
    """
    mu, re, w = MU_EARTH_M3_S2, R_EARTH_M, OMEGA_EARTH_RAD_S
    k_drag = 0.5 / ballistic_coefficient
    j2_k = 1.5 * J2_EARTH * mu * re**2
    count = counter if counter is not None else [0]
    m_sc = mass_kg if mass_kg is not None else 1.0

    def rhs(_t: float, y: np.ndarray) -> list[float]:
        count[0] += 1
        x, yy, z, vx, vy, vz = y
        r2 = x * x + yy * yy + z * z
        r = math.sqrt(r2)
        g = -mu / (r2 * r)
        ax, ay, az = g * x, g * yy, g * z
        if j2:
            zr2 = z * z / r2
            f = j2_k / (r2 * r2 * r)
            ax += f * x * (5.0 * zr2 - 1.0)
            ay += f * yy * (5.0 * zr2 - 1.0)
            az += f * z * (5.0 * zr2 - 3.0)
        if corotating:
            ux, uy, uz = vx + w * yy, vy - w * x, vz
        else:
            ux, uy, uz = vx, vy, vz
        q = k_drag * density(r - re) * math.sqrt(ux * ux + uy * uy + uz * uz)
        ax -= q * ux
        ay -= q * uy
        az -= q * uz
        if tether is not None:
            fx, fy, fz = tether.force_n((x, yy, z), (ux, uy, uz))
            ax += fx / m_sc
            ay += fy / m_sc
            az += fz / m_sc
        return [vx, vy, vz, ax, ay, az]

    return rhs


@dataclass(frozen=True)
class PropagationResult:
    """Outcome of :func:`propagate_lifetime`.

    Attributes:
        lifetime_s: time to reach the re-entry altitude (s); ``nan`` if not reached.
        reentered: whether the re-entry event fired before ``max_time_s``.
        n_steps: accepted integrator steps; n_rhs: right-hand-side evaluations.
        wall_s: wall-clock run time (s).
        final_altitude_m: altitude at the end of the run (m).
    """

    lifetime_s: float
    reentered: bool
    n_steps: int
    n_rhs: int
    wall_s: float
    final_altitude_m: float


def _circular_start(r_m: float, inc_rad: float, j2_factor: float) -> list[float]:
    """State at the ascending node, horizontal speed sqrt(μ/r (1 + j2_factor))."""
    v = math.sqrt(MU_EARTH_M3_S2 / r_m * (1.0 + j2_factor))
    return [r_m, 0.0, 0.0, 0.0, v * math.cos(inc_rad), v * math.sin(inc_rad)]


def _j2_mean_start(r_mean_m: float, inc_rad: float, iterations: int = 3) -> list[float]:
    """Start state whose one-orbit time-mean radius under two-body + J2 is ``r_mean_m``.

    Speed: the orbit-averaged circular speed v² = μ/r (1 + 3/2 J2 (R/r)² (1 - 3/2 sin² i))
    (mean radial J2 acceleration over an inclined circular orbit); radius: corrected by
    propagating one drag-free orbit and shifting the start by (target - mean), repeated.
    """
    rhs = equations_of_motion(1.0, lambda _h: 0.0, j2=True)  # drag-free
    r_start = r_mean_m
    for _ in range(iterations):
        factor = 1.5 * J2_EARTH * (R_EARTH_M / r_start) ** 2 * (1.0 - 1.5 * math.sin(inc_rad) ** 2)
        y0 = _circular_start(r_start, inc_rad, factor)
        period = 2.0 * math.pi * math.sqrt(r_start**3 / MU_EARTH_M3_S2)
        t = np.linspace(0.0, period, 201)
        sol = solve_ivp(rhs, (0.0, period), y0, method="DOP853", rtol=1e-10, atol=1e-6, t_eval=t)
        r_mean = float(np.mean(np.linalg.norm(sol.y[:3, :-1], axis=0)))
        r_start += r_mean_m - r_mean
    factor = 1.5 * J2_EARTH * (R_EARTH_M / r_start) ** 2 * (1.0 - 1.5 * math.sin(inc_rad) ** 2)
    return _circular_start(r_start, inc_rad, factor)


def propagate_lifetime(
    altitude_m: float,
    ballistic_coefficient: float,
    atmosphere: Atmosphere,
    *,
    inclination_deg: float = 0.0,
    j2: bool = False,
    corotating: bool = False,
    tether: ElectrodynamicTether | None = None,
    mass_kg: float | None = None,
    rtol: float = 1e-9,
    reentry_altitude_m: float = REENTRY_ALTITUDE_M,
    max_time_s: float = 50 * 365.25 * 86400.0,
    density: ScalarDensity | None = None,
) -> PropagationResult:
    """Propagate a circular orbit from ``altitude_m`` until re-entry (module docstring).

    Args:
        altitude_m: start altitude (m) above the reference sphere.
        ballistic_coefficient: b_c = m/(C_D A) (kg/m²).
        atmosphere: density model (sampled once into a :class:`ScalarDensity`).
        inclination_deg: orbit inclination (deg); matters with J2, co-rotation or a tether.
        j2: include the J2 zonal term.
        corotating: the atmosphere rotates rigidly with the Earth.
        tether: electrodynamic tether force model (needs ``mass_kg``).
        rtol: relative tolerance of DOP853 (absolute: 1e-3·rtol/1e-9 m, m/s scaled).
        max_time_s: give up after this simulated time.
        density: a prebuilt :class:`ScalarDensity` of ``atmosphere`` to reuse.
    """
    if not (math.isfinite(altitude_m) and altitude_m > reentry_altitude_m):
        raise ValueError(
            f"altitude_m must be above the re-entry altitude {reentry_altitude_m:g} m, "
            f"got {altitude_m!r}"
        )
    if not (math.isfinite(ballistic_coefficient) and ballistic_coefficient > 0.0):
        raise ValueError(f"ballistic_coefficient must be > 0 kg/m², got {ballistic_coefficient!r}")
    if tether is not None and not (mass_kg is not None and mass_kg > 0.0):
        raise ValueError(f"mass_kg must be > 0 when a tether is given, got {mass_kg!r}")
    rho_of = density if density is not None else ScalarDensity(atmosphere)
    counter = [0]
    rhs = equations_of_motion(
        ballistic_coefficient,
        rho_of,
        j2=j2,
        corotating=corotating,
        tether=tether,
        mass_kg=mass_kg,
        counter=counter,
    )
    re = R_EARTH_M

    def reentry(_t: float, y: np.ndarray) -> float:
        return math.sqrt(y[0] ** 2 + y[1] ** 2 + y[2] ** 2) - re - reentry_altitude_m

    reentry.terminal = True  # type: ignore[attr-defined]
    reentry.direction = -1  # type: ignore[attr-defined]

    r0 = re + altitude_m
    inc = math.radians(inclination_deg)
    y0 = _j2_mean_start(r0, inc) if j2 else _circular_start(r0, inc, 0.0)
    scale = rtol / 1e-9
    atol = [1e-3 * scale] * 3 + [1e-6 * scale] * 3
    start = time.perf_counter()
    sol = solve_ivp(
        rhs,
        (0.0, max_time_s),
        y0,
        method="DOP853",
        rtol=rtol,
        atol=atol,
        events=reentry,
        dense_output=False,
    )
    wall = time.perf_counter() - start
    if sol.status == -1:
        raise RuntimeError(f"propagation failed: {sol.message}")
    hit = len(sol.t_events[0]) > 0
    final = sol.y[:, -1]
    return PropagationResult(
        lifetime_s=float(sol.t_events[0][0]) if hit else math.nan,
        reentered=hit,
        n_steps=len(sol.t) - 1,
        n_rhs=counter[0],
        wall_s=wall,
        final_altitude_m=float(math.sqrt(final[0] ** 2 + final[1] ** 2 + final[2] ** 2) - re),
    )
