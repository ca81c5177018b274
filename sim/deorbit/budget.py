"""Propulsion budget: Tsiolkovsky Δv, burn time, propellant after a manoeuvre plan.

Pure ``math`` (no numpy, no scipy, nothing of the project), so flight code may copy the
formulas verbatim. SI units throughout.

    Δv = g0 · Isp · ln(m0 / mf)                       (rocket equation, SPEC.md §2)
    ṁ  = F / (g0 · Isp)                               (mass flow at thrust F)
    m_p(Δv; m) = m · (1 - exp(-Δv / (g0 · Isp)))      (propellant for Δv starting at mass m)
    t_burn = m_p / ṁ

SPEC.md §2 module: m0 = 1.3 kg, mf = 1.24 kg (60 g propellant), Isp = 0.6 s (the study's
value, far below cold-gas practice) and 0.5 N with all four nozzles → Δv ≈ 0.28 m/s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = [
    "G0_M_S2",
    "ManoeuvreStep",
    "burn_time_s",
    "delta_v_m_s",
    "mass_flow_kg_s",
    "plan_manoeuvres",
    "propellant_for_delta_v_kg",
]

#: Standard gravity (m/s²), exact by definition; the g0 of the rocket equation.
G0_M_S2 = 9.80665


def _finite(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def _positive(name: str, value: float, unit: str) -> float:
    v = _finite(name, value)
    if v <= 0.0:
        raise ValueError(f"{name} must be > 0 {unit}, got {value!r}")
    return v


def delta_v_m_s(m0_kg: float, mf_kg: float, isp_s: float) -> float:
    """Ideal Δv = g0 Isp ln(m0/mf) (m/s); requires m0 > mf > 0 and Isp > 0."""
    m0 = _positive("m0_kg", m0_kg, "kg")
    mf = _positive("mf_kg", mf_kg, "kg")
    isp = _positive("isp_s", isp_s, "s")
    if mf >= m0:
        raise ValueError(
            f"mf_kg must be < m0_kg (propellant is burnt, mass cannot grow), got mf_kg={mf_kg!r} "
            f">= m0_kg={m0_kg!r}"
        )
    return G0_M_S2 * isp * math.log(m0 / mf)


def mass_flow_kg_s(thrust_n: float, isp_s: float) -> float:
    """Propellant mass flow ṁ = F / (g0 Isp) (kg/s) at thrust ``thrust_n``."""
    f = _positive("thrust_n", thrust_n, "N")
    isp = _positive("isp_s", isp_s, "s")
    return f / (G0_M_S2 * isp)


def propellant_for_delta_v_kg(delta_v: float, mass_kg: float, isp_s: float) -> float:
    """Propellant (kg) to give mass ``mass_kg`` a velocity change ``delta_v`` (m/s, ≥ 0)."""
    dv = _finite("delta_v", delta_v)
    if dv < 0.0:
        raise ValueError(f"delta_v must be >= 0 m/s, got {delta_v!r}")
    m = _positive("mass_kg", mass_kg, "kg")
    isp = _positive("isp_s", isp_s, "s")
    return m * -math.expm1(-dv / (G0_M_S2 * isp))


def burn_time_s(delta_v: float, mass_kg: float, isp_s: float, thrust_n: float) -> float:
    """Burn time (s) for Δv starting at ``mass_kg`` at constant thrust: m_p / ṁ."""
    return propellant_for_delta_v_kg(delta_v, mass_kg, isp_s) / mass_flow_kg_s(thrust_n, isp_s)


@dataclass(frozen=True, slots=True)
class ManoeuvreStep:
    """One manoeuvre of a plan: its Δv (m/s), propellant used (kg), burn time (s), the mass
    and propellant left after it (kg), and whether there was propellant enough."""

    delta_v_m_s: float
    propellant_kg: float
    burn_time_s: float
    mass_after_kg: float
    propellant_left_kg: float
    feasible: bool


def plan_manoeuvres(
    delta_vs_m_s: Sequence[float], m0_kg: float, mf_kg: float, isp_s: float, thrust_n: float
) -> list[ManoeuvreStep]:
    """Fly the manoeuvres in order from m0; dry mass mf bounds the propellant (m0 - mf).

    A step that needs more propellant than is left is marked infeasible and uses none; the
    following steps are still evaluated from the same mass, so a plan shows every shortfall.
    """
    delta_v_m_s(m0_kg, mf_kg, isp_s)  # validates m0 > mf > 0, Isp > 0
    mass_flow_kg_s(thrust_n, isp_s)  # validates thrust
    mass = float(m0_kg)
    dry = float(mf_kg)
    steps = []
    for k, dv in enumerate(delta_vs_m_s):
        dv_k = _finite(f"delta_vs_m_s[{k}]", dv)
        if dv_k < 0.0:
            raise ValueError(f"delta_vs_m_s[{k}] must be >= 0 m/s, got {dv!r}")
        need = propellant_for_delta_v_kg(dv_k, mass, isp_s)
        left = mass - dry
        ok = need <= left * (1.0 + 1e-12)
        if ok:
            mass -= need
        steps.append(
            ManoeuvreStep(
                delta_v_m_s=dv_k,
                propellant_kg=need if ok else 0.0,
                burn_time_s=burn_time_s(dv_k, mass + need if ok else mass, isp_s, thrust_n),
                mass_after_kg=mass,
                propellant_left_kg=max(mass - dry, 0.0),
                feasible=ok,
            )
        )
    return steps
