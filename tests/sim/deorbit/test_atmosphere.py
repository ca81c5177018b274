"""Atmosphere models: published table, NRLMSIS tabulation, activity presets, validation."""

from __future__ import annotations

import math

import numpy as np
import pymsis
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.deorbit.atmosphere import (
    ACTIVITY_PRESETS,
    MSIS_DATE,
    VALLADO_TABLE_8_4,
    ExponentialAtmosphere,
    MsisAtmosphere,
    SolarActivity,
    get_atmosphere,
)


def test_exponential_reproduces_vallado_table_at_band_bases_and_scale_heights() -> None:
    """Reference: Vallado (2013) Table 8-4 — ρ(h0) = ρ0 and ln ρ falls by 1 per scale height."""
    atm = get_atmosphere("exponential", "moderate")
    for h0_km, rho0, scale_km in VALLADO_TABLE_8_4:
        assert atm.density(h0_km * 1e3) == pytest.approx(rho0, rel=1e-12)
        h_in = h0_km * 1e3 + 0.5 * scale_km * 1e3
        if (
            h0_km == 1000.0
            or h_in < next((b for b, _, _ in VALLADO_TABLE_8_4 if b > h0_km), math.inf) * 1e3
        ):
            assert atm.density(h_in) == pytest.approx(rho0 * math.exp(-0.5), rel=1e-12)
    # the published value at 400 km, one of the most quoted numbers
    assert atm.density(400e3) == pytest.approx(3.725e-12, rel=1e-12)


def test_density_is_vectorised_and_keeps_shape() -> None:
    """density() takes any array shape and returns the same shape (interface contract)."""
    h = np.linspace(150e3, 900e3, 12).reshape(3, 4)
    for model in ("exponential", "msis"):
        atm = get_atmosphere(model)
        rho = atm.density(h)
        assert rho.shape == (3, 4)
        assert np.all(np.diff(rho.ravel()) < 0), "density falls with altitude"
        assert atm.name == model and atm.activity == "moderate"


def test_msis_table_matches_direct_pymsis_between_grid_nodes() -> None:
    """Reference: pymsis evaluated directly at off-grid altitudes (same global-mean recipe);
    log-linear interpolation on the 2 km grid is within 0.1 %."""
    atm = MsisAtmosphere("moderate")
    h_km = np.array([301.0, 455.0, 613.0, 799.0])
    lons = np.arange(0.0, 360.0, 30.0)
    lats = np.linspace(-80.0, 80.0, 9)
    out = pymsis.calculate(
        np.datetime64(MSIS_DATE), lons, lats, h_km, 150.0, 150.0, [[15.0] * 7], version=2.1
    )
    rho = out[0, :, :, :, pymsis.Variable.MASS_DENSITY]
    w = np.cos(np.radians(lats))
    direct = np.einsum("ijk,j->k", rho, w) / (w.sum() * len(lons))
    np.testing.assert_allclose(atm.density(h_km * 1e3), direct, rtol=1e-3)


@pytest.mark.parametrize("model", ["exponential", "msis"])
def test_density_rises_with_solar_activity(model: str) -> None:
    """Physics: a hotter thermosphere (higher F10.7, ap) is denser at orbital altitudes."""
    h = np.linspace(300e3, 900e3, 13)
    low, mod, high = (get_atmosphere(model, a).density(h) for a in ("low", "moderate", "high"))
    assert np.all(low < mod) and np.all(mod < high)
    # solar-cycle swing at 500 km is large (a factor of several), not a rounding effect
    i = 4
    assert high[i] / low[i] > 5.0


def test_msis_moderate_is_close_to_the_cira_table() -> None:
    """Independent models agree to the expected degree: NRLMSIS at F10.7 = 150 and the
    CIRA-72 mean table are within a factor of 1.5 at 300-500 km (the table is a
    mean-activity profile, MSIS moderate slightly hotter)."""
    h = np.array([300e3, 400e3, 500e3])
    ratio = get_atmosphere("msis").density(h) / get_atmosphere("exponential").density(h)
    assert np.all((ratio > 1 / 1.5) & (ratio < 1.5))


def test_describe_names_model_preset_and_indices() -> None:
    """Every result can say which model and preset made it (SPEC §4)."""
    d = get_atmosphere("msis", "high").describe()
    assert d["atmosphere"] == "msis" and d["activity"] == "high"
    assert d["f107_sfu"] == 250.0 and d["ap"] == ACTIVITY_PRESETS["high"].ap
    assert str(get_atmosphere("exponential").describe()["source"]).startswith("Vallado")


def test_unknown_model_and_activity_are_rejected_by_name() -> None:
    with pytest.raises(ValueError, match="model must be one of"):
        get_atmosphere("jacchia")
    with pytest.raises(ValueError, match=r"activity must be one of .*'extreme'"):
        get_atmosphere("msis", "extreme")
    with pytest.raises(ValueError, match="activity"):
        ExponentialAtmosphere("medium")


@given(
    st.one_of(
        st.floats(max_value=-1e-9, allow_nan=False, allow_infinity=True),
        st.just(math.nan),
        st.just(math.inf),
    )
)
def test_bad_altitudes_are_rejected(bad: float) -> None:
    """Validator property: any negative or non-finite altitude raises ValueError naming it."""
    for model in ("exponential", "msis"):
        with pytest.raises(ValueError, match="altitude_m"):
            get_atmosphere(model).density(np.array([400e3, bad]))


@given(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=0.0, max_value=1000.0),
)
def test_solar_activity_validator(f107: float, ap_ok: float) -> None:
    """Validator property: SolarActivity accepts exactly finite F10.7 in [0, 1000]."""
    valid = math.isfinite(f107) and 0.0 <= f107 <= 1000.0
    if valid:
        assert SolarActivity("x", f107, f107, min(ap_ok, 400.0)).f107_sfu == f107
    else:
        with pytest.raises(ValueError, match="f107_sfu"):
            SolarActivity("x", f107, 150.0, 15.0)
