"""Inflatable drag device fed by a subliming solid through a valve, with a leak.

With the valve open, vapour flows in towards the sublimate's vapour pressure p_s(T)
with time constant τ_f; a puncture leaks with time constant τ_l:

    dp/dt = (p_s − p)/τ_f · [open] − p/τ_l

For constant T and valve state this is linear with the exact solution
p(t) = p∞ + (p0 − p∞) e^{−t/τ}, 1/τ = [open]/τ_f + 1/τ_l, p∞ = [open] p_s τ/τ_f, which the
step uses (exact for any dt). The sublimate consumed equals the vapour that leaks
(ideal gas, n = pV/RT): ṁ = (p V M / (R T)) / τ_l; when it is gone p_s = 0.
Defaults *(assumed)*: benzoic acid (SPEC §2), 30 g, 0.05 m³, τ_f = 60 s, τ_l = 30 days.
"""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field

from sim.devices.models.sublimation import BENZOIC_ACID, R_GAS, Sublimate


class InflatableParams(BaseModel):
    """Inflatable and valve parameters."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    sublimate: Sublimate = BENZOIC_ACID
    sublimate_kg: float = Field(default=0.030, ge=0.0)
    volume_m3: float = Field(default=0.05, gt=0.0)
    temperature_k: float = Field(default=298.15, gt=0.0)
    tau_fill_s: float = Field(default=60.0, gt=0.0)
    tau_leak_s: float = Field(default=30 * 86400.0, gt=0.0)


class InflatableModel:
    """State and stepping of the inflatable."""

    def __init__(self, params: InflatableParams | None = None) -> None:
        self.p = params or InflatableParams()
        self.pressure_pa = 0.0
        self.open = False
        self.sublimate_kg = self.p.sublimate_kg

    def source_pressure_pa(self) -> float:
        """Vapour pressure of what is left of the sublimate, Pa."""
        if self.sublimate_kg <= 0.0:
            return 0.0
        return self.p.sublimate.vapour_pressure_pa(self.p.temperature_k)

    def step(self, dt_s: float) -> None:
        """Advance by ``dt_s`` (exact for constant valve state and temperature)."""
        p = self.p
        rate = (1.0 / p.tau_fill_s if self.open else 0.0) + 1.0 / p.tau_leak_s
        tau = 1.0 / rate
        p_inf = self.source_pressure_pa() * tau / p.tau_fill_s if self.open else 0.0
        p0 = self.pressure_pa
        decay = math.exp(-dt_s / tau)
        self.pressure_pa = p_inf + (p0 - p_inf) * decay
        # leaked vapour over the step: ∫p dt / τ_l, p exponential
        mean_p = p_inf + (p0 - p_inf) * (tau / dt_s) * (1.0 - decay) if dt_s > 0 else p0
        leaked_mol = mean_p * p.volume_m3 / (R_GAS * p.temperature_k) * dt_s / p.tau_leak_s
        self.sublimate_kg = max(
            0.0, self.sublimate_kg - leaked_mol * p.sublimate.molar_mass_kg_per_mol
        )
