"""Vapour pressure of a subliming solid: the Clausius–Clapeyron relation.

    p(T) = p_ref · exp( −(ΔH_sub / R) · (1/T − 1/T_ref) )

with ΔH_sub the molar enthalpy of sublimation (taken constant over the range), R the gas
constant. Reference values *(assumed; configurable)*:

- naphthalene (thruster propellant default): p_ref = 10.9 Pa at 298.15 K,
  ΔH_sub = 72.6 kJ/mol, M = 0.12817 kg/mol;
- benzoic acid (inflatable, SPEC §2): p_ref = 0.10 Pa at 298.15 K,
  ΔH_sub = 89.7 kJ/mol, M = 0.12212 kg/mol.
"""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field

R_GAS = 8.314462618


class Sublimate(BaseModel):
    """A subliming solid."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    p_ref_pa: float = Field(gt=0.0)
    t_ref_k: float = Field(gt=0.0)
    h_sub_j_per_mol: float = Field(gt=0.0)
    molar_mass_kg_per_mol: float = Field(gt=0.0)

    def vapour_pressure_pa(self, temperature_k: float) -> float:
        """Equilibrium vapour pressure at ``temperature_k``, Pa."""
        if not temperature_k > 0.0:
            raise ValueError(f"temperature_k={temperature_k!r}: expected > 0 K")
        return self.p_ref_pa * math.exp(
            -self.h_sub_j_per_mol / R_GAS * (1.0 / temperature_k - 1.0 / self.t_ref_k)
        )


NAPHTHALENE = Sublimate(
    name="naphthalene", p_ref_pa=10.9, t_ref_k=298.15, h_sub_j_per_mol=72.6e3,
    molar_mass_kg_per_mol=0.12817,
)  # fmt: skip
BENZOIC_ACID = Sublimate(
    name="benzoic acid", p_ref_pa=0.10, t_ref_k=298.15, h_sub_j_per_mol=89.7e3,
    molar_mass_kg_per_mol=0.12212,
)  # fmt: skip
