"""Drag-shield loads and the plate-deflection bound: closed forms and units."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.deorbit.atmosphere import get_atmosphere
from sim.deorbit.constants import G0_M_S2, MU_EARTH_M3_S2, R_EARTH_M
from sim.deorbit.shield import (
    ALPHA_CLAMPED_CIRCULAR,
    alpha_simply_supported_circular,
    drag_deceleration_m_s2,
    flexural_rigidity_n_m,
    plate_max_deflection_m,
    shield_pressure_from_weight_pa,
    shield_pressure_pa,
)


def test_shield_pressure_forms_agree_and_equal_cd_times_dynamic_pressure() -> None:
    """Closed form: decelerating the whole spacecraft (m, C_D, A) over its own area needs
    p = m a / A = C_D ½ρV² (the drag per unit area); the printed p = M_s a/(g A_ab) with M_s
    the weight m g gives the same number."""
    h = 400e3
    rho = float(get_atmosphere().density(h))
    v = math.sqrt(MU_EARTH_M3_S2 / (R_EARTH_M + h))
    m, area, cd = 4.0, 0.346, 2.7
    acc = drag_deceleration_m_s2(rho, v, m / (cd * area))
    p = shield_pressure_pa(m, acc, area)
    assert p == pytest.approx(cd * 0.5 * rho * v * v, rel=1e-12)
    assert shield_pressure_from_weight_pa(m * G0_M_S2, acc, area) == pytest.approx(p, rel=1e-12)
    # order of magnitude at 400 km: micro-pascals
    assert 1e-6 < p < 1e-3


def test_shield_pressure_has_units_of_pressure() -> None:
    """Units by scaling: in (g, cm, s), m a / A must scale as a pressure: 1 Pa = 10 g/(cm s²)."""
    p_si = shield_pressure_pa(2.0, 3e-5, 0.3)
    p_cgs = shield_pressure_pa(2.0e3, 3e-5 * 100.0, 0.3 * 1e4)
    assert p_cgs == pytest.approx(p_si * 10.0, rel=1e-12)


def test_plate_deflection_bound_is_a_length_when_span_is_a_length() -> None:
    """Units by scaling: with q in Pa, D in N·m and the span a length, w = α q a⁴/D is a
    length — in (mm, N, s, t) units (q → N/mm² ×1e-6, D → N·mm ×1e3, a → mm ×1e3) the
    result is 1000× the metre value. Taking the printed "A" as an area would scale as m⁵."""
    d = flexural_rigidity_n_m(3e9, 50e-6, 0.34)  # 50 μm Kapton-like film, E = 3 GPa
    w_si = plate_max_deflection_m(ALPHA_CLAMPED_CIRCULAR, 1e-4, 0.5, d)
    w_mm = plate_max_deflection_m(ALPHA_CLAMPED_CIRCULAR, 1e-4 * 1e-6, 0.5 * 1e3, d * 1e3)
    assert w_mm == pytest.approx(w_si * 1e3, rel=1e-12)
    as_area = plate_max_deflection_m(ALPHA_CLAMPED_CIRCULAR, 1e-4, math.pi * 0.25, d)
    as_area_mm = plate_max_deflection_m(
        ALPHA_CLAMPED_CIRCULAR, 1e-4 * 1e-6, math.pi * 0.25 * 1e6, d * 1e3
    )
    assert as_area_mm / as_area == pytest.approx(1e15, rel=1e-9)  # m⁵ → mm⁵


def test_plate_coefficients_from_plate_theory() -> None:
    """Timoshenko & Woinowsky-Krieger §62: clamped circular plate w0 = q a⁴/(64 D); simply
    supported w0 = (5+ν) q a⁴/(64(1+ν) D), i.e. 4.08× the clamped value at ν = 0.3;
    D = E t³/(12(1-ν²)) (steel, 1 mm: 18 315 N·m)."""
    assert ALPHA_CLAMPED_CIRCULAR == 1.0 / 64.0
    assert alpha_simply_supported_circular(0.3) / ALPHA_CLAMPED_CIRCULAR == pytest.approx(
        5.3 / 1.3, rel=1e-12
    )
    assert flexural_rigidity_n_m(200e9, 1e-3, 0.3) == pytest.approx(
        200e9 * 1e-9 / (12 * 0.91), rel=1e-12
    )


bad = st.one_of(st.floats(max_value=-1e-300), st.just(math.nan), st.just(math.inf))


@given(bad)
def test_validators_reject_negative_and_non_finite(value: float) -> None:
    """Validator property: every input names itself when negative or non-finite."""
    with pytest.raises(ValueError, match="area_m2"):
        shield_pressure_pa(1.0, 1.0, value)
    with pytest.raises(ValueError, match="mass_kg"):
        shield_pressure_pa(value, 1.0, 1.0)
    with pytest.raises(ValueError, match="span_m"):
        plate_max_deflection_m(0.01, 1.0, value, 1.0)
    with pytest.raises(ValueError, match="thickness_m"):
        flexural_rigidity_n_m(1e9, value, 0.3)
    with pytest.raises(ValueError, match="ballistic_coefficient"):
        drag_deceleration_m_s2(1e-12, 7.7e3, value)
