"""Sublimate cold-gas thruster on the MEMS nozzle chip.

- Chamber (plenum) pressure: the propellant's vapour pressure at the chip temperature,
  Clausius–Clapeyron (``models.sublimation``), while propellant remains; 0 when empty.
- Thrust of one open nozzle: F₁ = (F_all / 4) · p_c / p_nom, so all four nozzles give
  F_all = 0.5 N (SPEC §2) at the nominal temperature T_nom (p_nom = p_vap(T_nom)).
- Mass flow ṁ = F / (g0 · Isp), Isp a parameter (default 0.6 s, the study's value — far
  below cold-gas practice; SPEC §2). Over a burn the mass falls so that
  Δv = g0 · Isp · ln(m0 / mf) (Tsiolkovsky).
- Temperature: first-order lag to the environment with time constant ``tau_thermal_s``
  plus heater power / heat capacity; the heater is a thermostat (on below setpoint).
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from sim.devices.models.sublimation import NAPHTHALENE, Sublimate

G0 = 9.80665


class ThrusterParams(BaseModel):
    """Thruster parameters (*assumed* unless SPEC §2 gives them)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    thrust_all_n: float = Field(default=0.5, gt=0.0)
    isp_s: float = Field(default=0.6, gt=0.0)
    propellant_kg: float = Field(default=0.060, ge=0.0)
    propellant: Sublimate = NAPHTHALENE
    t_nominal_k: float = Field(default=313.15, gt=0.0)
    t_initial_k: float = Field(default=313.15, gt=0.0)
    t_environment_k: float = Field(default=293.15, gt=0.0)
    tau_thermal_s: float = Field(default=600.0, gt=0.0)
    heater_power_w: float = Field(default=1.0, ge=0.0)
    heat_capacity_j_per_k: float = Field(default=60.0, gt=0.0)


class ThrusterModel:
    """State and stepping of the thruster."""

    def __init__(self, params: ThrusterParams | None = None) -> None:
        self.p = params or ThrusterParams()
        self.propellant_kg = self.p.propellant_kg
        self.temperature_k = self.p.t_initial_k
        self.heater_enabled = False
        self.heater_on = False
        self.heater_setpoint_k = 293.15
        self.fire_mask = 0
        self.fire_until_s = -math.inf
        self.pulses_fired = 0
        self.p_nominal_pa = self.p.propellant.vapour_pressure_pa(self.p.t_nominal_k)
        self.impulse_ns = 0.0
        self._thermal_dt = math.nan  # dt of the cached thermal factors below
        self._heat_k = self._decay = math.nan

    def chamber_pressure_pa(self) -> float:
        """Plenum pressure, Pa."""
        if self.propellant_kg <= 0.0:
            return 0.0
        return self.p.propellant.vapour_pressure_pa(self.temperature_k)

    def nozzle_thrust_n(self, t_s: float) -> np.ndarray:
        """Thrust of each nozzle (4,) at time ``t_s``, N."""
        if t_s >= self.fire_until_s or self.propellant_kg <= 0.0:
            return np.zeros(4)
        per = self.p.thrust_all_n / 4.0 * self.chamber_pressure_pa() / self.p_nominal_pa
        return np.array([per if self.fire_mask >> i & 1 else 0.0 for i in range(4)])

    def open_mask(self, t_s: float) -> int:
        """Nozzles open at ``t_s``."""
        return self.fire_mask if t_s < self.fire_until_s and self.propellant_kg > 0 else 0

    def fire(self, t_s: float, mask: int, pulse_s: float) -> None:
        """Open ``mask`` from ``t_s`` for ``pulse_s``."""
        self.fire_mask = mask & 0xF
        self.fire_until_s = t_s + pulse_s
        self.pulses_fired += 1

    def preview(self, t_s: float, dt_s: float) -> tuple[np.ndarray, float, float]:
        """Mean nozzle thrusts (4,) N and mass flow kg/s over [t, t + dt], and the seconds
        of firing in it — a pulse ending or the propellant running out inside the step is
        prorated. Changes nothing."""
        if dt_s <= 0.0 or t_s >= self.fire_until_s or self.propellant_kg <= 0.0:
            return np.zeros(4), 0.0, 0.0  # idle: what the general path gives, sooner
        thrust = self.nozzle_thrust_n(t_s)
        if not thrust.any():
            return np.zeros(4), 0.0, 0.0
        on_s = min(dt_s, self.fire_until_s - t_s)
        mdot = float(thrust.sum()) / (G0 * self.p.isp_s)
        on_s = min(on_s, self.propellant_kg / mdot)  # runs dry inside the step
        frac = on_s / dt_s
        return thrust * frac, mdot * frac, on_s

    def step(self, t_s: float, dt_s: float) -> tuple[np.ndarray, float]:
        """Advance from ``t_s`` by ``dt_s``; returns the mean nozzle thrusts (4,) N and
        mass flow kg/s over the step (as ``preview``)."""
        thrust, mdot, _ = self.preview(t_s, dt_s)
        if mdot:  # (idle: both would add zero)
            self.propellant_kg = max(self.propellant_kg - mdot * dt_s, 0.0)
            self.impulse_ns += float(thrust.sum()) * dt_s
        self.step_thermal(dt_s)
        return thrust, mdot

    def idle(self, t_s: float) -> bool:
        """No nozzle fires at ``t_s`` nor after it (the pulse is over or no propellant):
        ``step`` from ``t_s`` would then change the temperature only."""
        return t_s >= self.fire_until_s or self.propellant_kg <= 0.0

    def step_thermal(self, dt_s: float) -> None:
        """The thermal part of ``step`` (the whole of it for an idle chip, ``idle``)."""
        # thermal: exact first-order lag plus heater input
        self.heater_on = self.heater_enabled and self.temperature_k < self.heater_setpoint_k
        if dt_s != self._thermal_dt:  # the step rarely changes: its factors once per dt
            self._thermal_dt = dt_s
            self._heat_k = self.p.heater_power_w * dt_s / self.p.heat_capacity_j_per_k
            self._decay = math.exp(-dt_s / self.p.tau_thermal_s)
        heat_k, decay = self._heat_k, self._decay
        env = self.p.t_environment_k
        self.temperature_k = env + (self.temperature_k - env) * decay
        if self.heater_on:
            self.temperature_k += heat_k
