"""Results for the command line: lifetime, required b_c, comparison table/plot, benchmark.

Each function returns plain JSON-able data (dicts, lists, floats) and states the
atmosphere model and activity preset it used. Heavy imports (matplotlib) stay inside.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from sim.deorbit.atmosphere import ACTIVITY_PRESETS, get_atmosphere
from sim.deorbit.constants import MU_EARTH_M3_S2, R_EARTH_M, YEAR_S
from sim.deorbit.lifetime import (
    ballistic_coefficient_kg_m2,
    lifetime_table,
    orbital_lifetime_s,
    printed_required_bc,
    required_ballistic_coefficient_kg_m2,
)

#: SPEC.md §4 configurations: name → (mass kg, area m², C_D).
CONFIGURATIONS: dict[str, tuple[float, float, float]] = {
    "3U alone": (3.5, 0.01, 2.0),
    "3U + inflatable": (4.0, 0.346, 2.7),
}
#: The disposal rule (years) marked in comparisons.
DISPOSAL_RULE_YEARS = 25.0


def _altitude_m(altitude_km: float) -> float:
    if not (math.isfinite(altitude_km) and 100.0 < altitude_km <= 2000.0):
        raise ValueError(f"altitude must be in (100, 2000] km, got {altitude_km!r}")
    return altitude_km * 1e3


def lifetime_report(
    mass_kg: float,
    area_m2: float,
    cd: float,
    altitude_km: float,
    atmosphere: str = "exponential",
    activity: str = "moderate",
    tether_length_m: float | None = None,
    tether_current_a: float | None = None,
    inclination_deg: float = 0.0,
) -> dict[str, Any]:
    """Orbit-averaged lifetime of one configuration (optionally with an EDT)."""
    bc = ballistic_coefficient_kg_m2(mass_kg, area_m2, cd)
    h = _altitude_m(altitude_km)
    atm = get_atmosphere(atmosphere, activity)
    life_s = float(orbital_lifetime_s(h, bc, atm))
    out: dict[str, Any] = {
        "lifetime_years": life_s / YEAR_S,
        "lifetime_days": life_s / 86400.0,
        "ballistic_coefficient": bc,
        "ballistic_coefficient_units": "kg/m^2",
        "altitude_km": altitude_km,
        "reentry_altitude_km": 100.0,
        "atmosphere": atm.name,
        "activity": atm.activity,
        "atmosphere_detail": atm.describe(),
        "method": "orbit-averaged circular decay, da/dt = -sqrt(mu a) rho / b_c",
        "meets_25_year_rule": life_s / YEAR_S <= DISPOSAL_RULE_YEARS,
    }
    if (tether_length_m is None) != (tether_current_a is None):
        raise ValueError("give both --tether-length and --tether-current, or neither")
    if tether_length_m is not None and tether_current_a is not None:
        from sim.deorbit.tether import ElectrodynamicTether, lifetime_with_tether_s

        tether = ElectrodynamicTether(tether_length_m, tether_current_a)
        with_s = float(
            lifetime_with_tether_s(h, bc, mass_kg, atm, tether, inclination_deg=inclination_deg)
        )
        out["tether"] = {
            "length_m": tether_length_m,
            "current_a": tether_current_a,
            "inclination_deg": inclination_deg,
            "emf_v": float(tether.emf_v(h, inclination_deg)),
            "inclination_at_reentry_deg": float(tether.inclination_deg(100e3, h, inclination_deg)),
            "lifetime_years_with_tether": with_s / YEAR_S,
            "lifetime_years_without_tether": life_s / YEAR_S,
            "speed_up": life_s / with_s,
            "field_model": "untilted dipole, M = 7.71e22 A m^2 (IGRF-13 2020); "
            "constant mean current (assumed)",
        }
    return out


def required_bc_report(
    altitude_km: float,
    years: float,
    atmosphere: str = "exponential",
    activity: str = "moderate",
    mass_kg: float | None = None,
    cd: float | None = None,
) -> dict[str, Any]:
    """b_c needed to re-enter from H within N years, and the area that gives it."""
    if not (math.isfinite(years) and years > 0.0):
        raise ValueError(f"years must be finite and > 0, got {years!r}")
    h = _altitude_m(altitude_km)
    atm = get_atmosphere(atmosphere, activity)
    bc_req = float(required_ballistic_coefficient_kg_m2(h, years * YEAR_S, atm))
    rho = float(atm.density(h))
    out: dict[str, Any] = {
        "required_ballistic_coefficient": bc_req,
        "units": "kg/m^2",
        "altitude_km": altitude_km,
        "years": years,
        "atmosphere": atm.name,
        "activity": atm.activity,
        "atmosphere_detail": atm.describe(),
        "formula": "b_c,req = T / tau(H), tau(H) = integral of da / (sqrt(mu a) rho(a)) "
        "from 100 km to H (lifetime = b_c * tau exactly)",
        "printed_formula_value": printed_required_bc(h, rho),
        "printed_formula_units": "m^2 s^2 / kg (dimensionally wrong for a b_c; not used)",
    }
    if (mass_kg is None) != (cd is None):
        raise ValueError("give both --mass and --cd for the required area, or neither")
    if mass_kg is not None and cd is not None:
        if not (math.isfinite(mass_kg) and mass_kg > 0 and math.isfinite(cd) and cd > 0):
            raise ValueError(f"mass and cd must be finite and > 0, got {mass_kg!r}, {cd!r}")
        out["required_area_m2"] = mass_kg / (cd * bc_req)
    return out


def compare_table(
    atmosphere: str = "exponential", altitudes_km: np.ndarray | None = None
) -> dict[str, Any]:
    """Lifetime vs altitude for the SPEC §4 configurations at every activity preset."""
    h_km = np.arange(400.0, 801.0, 50.0) if altitudes_km is None else np.asarray(altitudes_km)
    rows: list[dict[str, Any]] = [{"altitude_km": float(h)} for h in h_km]
    ceilings: list[dict[str, Any]] = []
    fine_km = np.arange(100.5, 2000.0, 0.5)
    for name, (m, a, cd) in CONFIGURATIONS.items():
        bc = m / (cd * a)
        for act in ACTIVITY_PRESETS:
            atm = get_atmosphere(atmosphere, act)
            years = orbital_lifetime_s(h_km * 1e3, bc, atm) / YEAR_S
            for row, y in zip(rows, years, strict=True):
                row[f"{name} {act} (y)"] = float(y)
            fine = orbital_lifetime_s(fine_km * 1e3, bc, atm) / YEAR_S
            ceiling = float(np.interp(math.log(DISPOSAL_RULE_YEARS), np.log(fine), fine_km))
            ceilings.append(
                {
                    "configuration": name,
                    "ballistic_coefficient": bc,
                    "activity": act,
                    "max_altitude_for_25_years_km": ceiling,
                }
            )
    return {
        "atmosphere": atmosphere,
        "activities": list(ACTIVITY_PRESETS),
        "rule_years": DISPOSAL_RULE_YEARS,
        "table": rows,
        "max_altitude_for_25_years": ceilings,
    }


def compare_plot(atmosphere: str, out_dir: Path) -> Path:
    """PNG of lifetime vs altitude (400–800 km), both configurations, all presets."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    h_km = np.linspace(400.0, 800.0, 161)
    colours = {"low": "tab:blue", "moderate": "tab:green", "high": "tab:red"}
    styles = {"3U alone": "--", "3U + inflatable": "-"}
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for name, (m, a, cd) in CONFIGURATIONS.items():
        bc = m / (cd * a)
        for act, colour in colours.items():
            years = orbital_lifetime_s(h_km * 1e3, bc, get_atmosphere(atmosphere, act)) / YEAR_S
            ax.semilogy(
                h_km, years, styles[name], color=colour, label=f"{name} (b_c={bc:.3g}), {act}"
            )
    ax.axhline(DISPOSAL_RULE_YEARS, color="k", lw=1.2)
    ax.text(405, DISPOSAL_RULE_YEARS * 1.15, "25-year rule", fontsize=9)
    ax.set_xlabel("initial circular altitude (km)")
    ax.set_ylabel("orbital lifetime to 100 km (years)")
    ax.set_title(f"De-orbit lifetime, {atmosphere} atmosphere, low/moderate/high activity")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    path = out_dir / f"deorbit_lifetime_{atmosphere}.png"
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def bench(quick: bool = False) -> dict[str, Any]:
    """Run time against error: orbit-averaged lifetime vs direct numerical propagation.

    Cases: the drag-device configuration (4.0 kg, 0.346 m², C_D 2.7) from 400 and 500 km in
    the exponential (moderate) atmosphere, and from 400 km in NRLMSIS (moderate). For each,
    the reference is the numerical propagation at the tightest rtol; every other run
    reports its relative difference from it and its wall time.
    """
    from sim.deorbit.propagate import ScalarDensity, propagate_lifetime

    m, a, cd = CONFIGURATIONS["3U + inflatable"]
    bc = m / (cd * a)
    cases = [("exponential", 400.0), ("exponential", 500.0), ("msis", 400.0)]
    rtols = [1e-6, 1e-8] if quick else [1e-6, 1e-8, 1e-10]
    rows: list[dict[str, Any]] = []
    for model, h_km in cases:
        atm = get_atmosphere(model, "moderate")
        dens = ScalarDensity(atm)
        numeric = []
        for rtol in rtols:
            r = propagate_lifetime(h_km * 1e3, bc, atm, rtol=rtol, density=dens)
            numeric.append((rtol, r))
        ref = numeric[-1][1].lifetime_s
        for rtol, r in numeric:
            rows.append(
                {
                    "atmosphere": model,
                    "activity": "moderate",
                    "altitude_km": h_km,
                    "method": "numerical DOP853",
                    "setting": f"rtol={rtol:g}",
                    "lifetime_days": r.lifetime_s / 86400.0,
                    "rel_diff_vs_reference": r.lifetime_s / ref - 1.0,
                    "wall_s": r.wall_s,
                    "rhs_evals": r.n_rhs,
                }
            )
        for step in (10e3, 2e3, 250.0):
            t0 = time.perf_counter()
            table = lifetime_table.__wrapped__(atm, 100e3, 2000e3, step)  # uncached build
            life = bc * float(table.tau(h_km * 1e3))
            wall = time.perf_counter() - t0
            rows.append(
                {
                    "atmosphere": model,
                    "activity": "moderate",
                    "altitude_km": h_km,
                    "method": "orbit-averaged",
                    "setting": f"grid={step:g} m (table build + query)",
                    "lifetime_days": life / 86400.0,
                    "rel_diff_vs_reference": life / ref - 1.0,
                    "wall_s": wall,
                    "rhs_evals": None,
                }
            )
    # electrodynamic tether: 3U alone at 700 km, 51.6°, 500 m, 0.5 A, exponential moderate
    from sim.deorbit.tether import ElectrodynamicTether, lifetime_with_tether_s

    m3, a3, cd3 = CONFIGURATIONS["3U alone"]
    bc3 = m3 / (cd3 * a3)
    atm = get_atmosphere("exponential", "moderate")
    tether = ElectrodynamicTether(500.0, 0.5)
    numeric = [
        (
            rtol,
            propagate_lifetime(
                700e3, bc3, atm, tether=tether, mass_kg=m3, inclination_deg=51.6, rtol=rtol
            ),
        )
        for rtol in rtols
    ]
    ref = numeric[-1][1].lifetime_s
    for rtol, r in numeric:
        rows.append(
            {
                "atmosphere": "exponential + EDT 500 m 0.5 A, i=51.6 deg, 3U alone",
                "activity": "moderate",
                "altitude_km": 700.0,
                "method": "numerical DOP853",
                "setting": f"rtol={rtol:g}",
                "lifetime_days": r.lifetime_s / 86400.0,
                "rel_diff_vs_reference": r.lifetime_s / ref - 1.0,
                "wall_s": r.wall_s,
                "rhs_evals": r.n_rhs,
            }
        )
    t0 = time.perf_counter()
    life = float(lifetime_with_tether_s(700e3, bc3, m3, atm, tether, 51.6))
    rows.append(
        {
            "atmosphere": "exponential + EDT 500 m 0.5 A, i=51.6 deg, 3U alone",
            "activity": "moderate",
            "altitude_km": 700.0,
            "method": "orbit-averaged (drag + EDT, inclination drift)",
            "setting": "grid=250 m",
            "lifetime_days": life / 86400.0,
            "rel_diff_vs_reference": life / ref - 1.0,
            "wall_s": time.perf_counter() - t0,
            "rhs_evals": None,
        }
    )
    # a whole sweep with a warm table: 401 altitudes x 2 configurations x 3 presets
    sweep_h = np.linspace(400e3, 800e3, 401)
    atms = [get_atmosphere("exponential", act) for act in ACTIVITY_PRESETS]
    for atm in atms:
        lifetime_table(atm)
    t0 = time.perf_counter()
    for atm in atms:
        for mm, aa, cc in CONFIGURATIONS.values():
            orbital_lifetime_s(sweep_h, mm / (cc * aa), atm)
    sweep_wall = time.perf_counter() - t0
    return {
        "configuration": {"mass_kg": m, "area_m2": a, "cd": cd, "ballistic_coefficient": bc},
        "reference": f"numerical propagation at rtol={rtols[-1]:g}, same atmosphere",
        "cases": rows,
        "sweep_2400_lifetimes_wall_s": sweep_wall,
        "mu_m3_s2": MU_EARTH_M3_S2,
        "earth_radius_m": R_EARTH_M,
    }
