"""Orbit-averaged lifetime, required ballistic coefficient, per-revolution changes."""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import quad

from sim.deorbit.atmosphere import VALLADO_TABLE_8_4, get_atmosphere
from sim.deorbit.constants import MU_EARTH_M3_S2, R_EARTH_M, YEAR_S
from sim.deorbit.lifetime import (
    ballistic_coefficient_kg_m2,
    decay_rate_m_s,
    lifetime_table,
    orbital_lifetime_s,
    orbital_period_s,
    period_change_per_rev_s,
    printed_required_bc,
    required_ballistic_coefficient_kg_m2,
    semi_major_axis_change_per_rev_m,
)

BC_DEVICE = ballistic_coefficient_kg_m2(4.0, 0.346, 2.7)
BC_BARE = ballistic_coefficient_kg_m2(3.5, 0.01, 2.0)


def test_ballistic_coefficients_of_spec_configurations() -> None:
    """SPEC §4: b_c = m/(C_D A): 3.5/(2.0·0.01) = 175 and 4.0/(2.7·0.346) ≈ 4.282 kg/m²."""
    assert pytest.approx(175.0, rel=1e-12) == BC_BARE
    assert pytest.approx(4.0 / (2.7 * 0.346), rel=1e-12) == BC_DEVICE


def test_tau_matches_adaptive_quadrature_of_the_published_table() -> None:
    """Reference: scipy.integrate.quad of ∫ da/(sqrt(μa)ρ(a)) on Vallado's bands directly
    (independent of the grid, log-linear cells and interpolation of LifetimeTable). The
    density is log-linear on the grid exactly; the sqrt(a) factor is not, hence 1e-6."""
    atm = get_atmosphere("exponential", "moderate")
    table = lifetime_table(atm)
    bands = [b for b, _, _ in VALLADO_TABLE_8_4]
    for h_km in (250.0, 433.3, 617.0, 800.0):
        total = 0.0
        edges = [100.0] + [b for b in bands if 100.0 < b < h_km] + [h_km]
        for lo, hi in itertools.pairwise(edges):
            total += quad(
                lambda h: 1.0 / (math.sqrt(MU_EARTH_M3_S2 * (R_EARTH_M + h)) * atm.density(h)),
                lo * 1e3,
                hi * 1e3,
                epsrel=1e-12,
            )[0]
        assert float(table.tau(h_km * 1e3)) == pytest.approx(total, rel=1e-6)


@pytest.mark.parametrize("model", ["exponential", "msis"])
def test_lifetime_is_proportional_to_ballistic_coefficient(model: str) -> None:
    """Averaged model: lifetime = b_c·τ(H) exactly in a fixed atmosphere (to 1e-12 here;
    the numerical propagation checks the same physics independently in test_propagate)."""
    atm = get_atmosphere(model)
    h = np.array([400e3, 550e3, 800e3])
    base = orbital_lifetime_s(h, BC_DEVICE, atm)
    for factor in (0.1, 3.0, BC_BARE / BC_DEVICE):
        np.testing.assert_allclose(
            orbital_lifetime_s(h, factor * BC_DEVICE, atm), factor * base, rtol=1e-12
        )


@pytest.mark.parametrize("model", ["exponential", "msis"])
@pytest.mark.parametrize("activity", ["low", "moderate", "high"])
def test_lifetime_rises_monotonically_with_altitude(model: str, activity: str) -> None:
    """Physics: density falls with height, so a higher start takes strictly longer."""
    h = np.linspace(101e3, 1999e3, 2000)
    life = orbital_lifetime_s(h, BC_DEVICE, get_atmosphere(model, activity))
    assert np.all(np.diff(life) > 0.0)


@pytest.mark.parametrize("model", ["exponential", "msis"])
def test_lifetime_falls_with_solar_activity(model: str) -> None:
    """Physics: low activity → longer lifetime than moderate, moderate → longer than high."""
    h = np.arange(400e3, 801e3, 50e3)
    for bc in (BC_DEVICE, BC_BARE):
        low, mod, high = (
            orbital_lifetime_s(h, bc, get_atmosphere(model, a)) for a in ("low", "moderate", "high")
        )
        assert np.all(low > mod) and np.all(mod > high)


def test_whole_altitude_sweep_is_fast() -> None:
    """Requirement: a sweep well under a second — 2000 altitudes x 2 configurations x 3
    presets, tables built from scratch included (< 0.5 s even on a loaded machine)."""
    start = time.perf_counter()
    h = np.linspace(400e3, 800e3, 2000)
    for act in ("low", "moderate", "high"):
        atm = get_atmosphere("exponential", act)
        table = lifetime_table.__wrapped__(atm)
        for bc in (BC_DEVICE, BC_BARE):
            assert np.all(bc * table.tau(h) > 0)
    assert time.perf_counter() - start < 0.5


def test_decay_rate_is_delta_a_per_rev_over_period() -> None:
    """SPEC §4 identity: da/dt = Δa_rev / P with Δa_rev = -2πρa²/b_c, P = 2π sqrt(a³/μ)."""
    atm = get_atmosphere()
    h = np.array([300e3, 500e3, 700e3])
    a = R_EARTH_M + h
    rho = atm.density(h)
    per_rev = semi_major_axis_change_per_rev_m(a, rho, BC_DEVICE)
    np.testing.assert_allclose(
        decay_rate_m_s(h, BC_DEVICE, atm), per_rev / orbital_period_s(a), rtol=1e-13
    )


def test_period_change_per_rev_is_dp_da_times_delta_a() -> None:
    """SPEC §4 closed-form consistency: ΔP_rev = -6π²(C_D A/m)ρa²/V equals dP/da·Δa_rev, with
    dP/da from a central finite difference of P = 2π sqrt(a³/μ) (independent of the formula)."""
    h = np.array([350e3, 500e3, 800e3])
    a = R_EARTH_M + h
    rho = get_atmosphere("msis").density(h)
    da = 1.0
    dp_da = (orbital_period_s(a + da) - orbital_period_s(a - da)) / (2 * da)
    expected = dp_da * semi_major_axis_change_per_rev_m(a, rho, BC_DEVICE)
    np.testing.assert_allclose(period_change_per_rev_s(a, rho, BC_DEVICE), expected, rtol=1e-7)
    # units: seconds per revolution, negative and tiny compared with the period
    assert np.all(period_change_per_rev_s(a, rho, BC_DEVICE) < 0)


def test_required_bc_reproduces_the_target_lifetime() -> None:
    """Inverse consistency: a body with b_c = b_c,req(H, T) has lifetime exactly T; the
    25-year b_c from 700 km lies between the two SPEC configurations (device helps)."""
    for model in ("exponential", "msis"):
        atm = get_atmosphere(model)
        for h_km, years in ((450.0, 0.1), (700.0, 25.0), (800.0, 25.0)):
            bc = required_ballistic_coefficient_kg_m2(h_km * 1e3, years * YEAR_S, atm)
            assert float(orbital_lifetime_s(h_km * 1e3, bc, atm)) == pytest.approx(
                years * YEAR_S, rel=1e-12
            )
    bc25 = float(required_ballistic_coefficient_kg_m2(700e3, 25 * YEAR_S, get_atmosphere()))
    assert BC_DEVICE < bc25 < BC_BARE


def _printed_in_units(length: float, mass: float, time_: float) -> float:
    """The printed formula evaluated at 700 km in a unit system where 1 m = ``length``
    units, 1 kg = ``mass`` units, 1 s = ``time_`` units."""
    h, re, he = 700e3 * length, R_EARTH_M * length, 100e3 * length
    mu = MU_EARTH_M3_S2 * length**3 / time_**2
    rho = float(get_atmosphere().density(700e3)) * mass / length**3
    return printed_required_bc(h, rho, earth_radius=re, mu=mu, reentry_altitude=he)


def test_printed_formula_is_not_a_ballistic_coefficient() -> None:
    """Dimensional analysis by change of units (SPEC §4 asks to show the defect): a quantity
    in kg/m² expressed in (km, g, min) must be multiplied by 1e3/1e-6 = 1e9. The printed
    formula instead transforms by (1e-3)²·(1/60)²/1e3 — the factor of m²·s²/kg — so its
    units are m²s²/kg (derived in sim.deorbit.lifetime's docstring), not kg/m²."""
    si = _printed_in_units(1.0, 1.0, 1.0)
    other = _printed_in_units(1e-3, 1e3, 1.0 / 60.0)  # km, g, min
    factor = other / si
    kg_per_m2 = 1e3 / (1e-3) ** 2
    m2_s2_per_kg = (1e-3) ** 2 * (1.0 / 60.0) ** 2 / 1e3
    assert factor == pytest.approx(m2_s2_per_kg, rel=1e-9)
    assert abs(math.log10(factor / kg_per_m2)) > 20  # not a kg/m² quantity at all
    # and it has no time input: it cannot answer "within 25 years"; its SI number is
    # nowhere near the correct requirement
    correct = float(required_ballistic_coefficient_kg_m2(700e3, 25 * YEAR_S, get_atmosphere()))
    assert si / correct > 1e6


def test_required_bc_is_dimensionally_consistent() -> None:
    """The replacement b_c,req = T/τ(H) is in kg/m²: doubling the allowed time doubles it,
    and the lifetime it implies is in seconds (checked with the inverse above)."""
    atm = get_atmosphere()
    one = required_ballistic_coefficient_kg_m2(600e3, 10 * YEAR_S, atm)
    two = required_ballistic_coefficient_kg_m2(600e3, 20 * YEAR_S, atm)
    assert float(two / one) == pytest.approx(2.0, rel=1e-12)


def test_out_of_range_inputs_are_rejected_by_name() -> None:
    atm = get_atmosphere()
    with pytest.raises(ValueError, match="altitude must be within"):
        orbital_lifetime_s(50e3, BC_DEVICE, atm)
    with pytest.raises(ValueError, match="altitude must be within"):
        orbital_lifetime_s(3000e3, BC_DEVICE, atm)
    with pytest.raises(ValueError, match="ballistic_coefficient"):
        orbital_lifetime_s(400e3, -1.0, atm)
    with pytest.raises(ValueError, match="lifetime_s"):
        required_ballistic_coefficient_kg_m2(400e3, 0.0, atm)
    with pytest.raises(ValueError, match="re-entry altitude"):
        required_ballistic_coefficient_kg_m2(90e3, YEAR_S, atm)


positive = st.floats(min_value=1e-6, max_value=1e6, allow_nan=False)
anything = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -1.0, math.inf])
)


@given(anything, anything, anything)
def test_ballistic_coefficient_validator(m: float, a: float, cd: float) -> None:
    """Validator property: accepts exactly finite positive m, A, C_D, else names the field."""
    values = {"mass_kg": m, "area_m2": a, "drag_coefficient": cd}
    bad = [k for k, v in values.items() if not (math.isfinite(v) and v > 0)]
    if bad:
        with pytest.raises(ValueError, match=bad[0]):
            ballistic_coefficient_kg_m2(m, a, cd)
        return
    denominator = cd * a
    expected = m / denominator if denominator > 0 else math.inf
    if math.isfinite(expected) and expected > 0:
        assert ballistic_coefficient_kg_m2(m, a, cd) == pytest.approx(expected)
    else:  # product under/overflows: still a clear error, never inf or 0
        with pytest.raises(ValueError, match="b_c = mass_kg"):
            ballistic_coefficient_kg_m2(m, a, cd)


@given(positive, positive, positive)
def test_ballistic_coefficient_accepts_positive(m: float, a: float, cd: float) -> None:
    """Validator property: any finite positive triple gives b_c = m/(C_D A) > 0."""
    assert ballistic_coefficient_kg_m2(m, a, cd) == pytest.approx(m / (cd * a), rel=1e-12)
