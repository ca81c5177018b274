"""Electrodynamic tether: dipole field, Lorentz force, lifetime with and without."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.deorbit.atmosphere import get_atmosphere
from sim.deorbit.constants import R_EARTH_M
from sim.deorbit.lifetime import ballistic_coefficient_kg_m2, orbital_lifetime_s
from sim.deorbit.propagate import propagate_lifetime
from sim.deorbit.tether import (
    ElectrodynamicTether,
    dipole_field_t,
    equatorial_field_t,
    lifetime_with_tether_s,
)

BC_BARE = ballistic_coefficient_kg_m2(3.5, 0.01, 2.0)


def test_dipole_field_closed_forms() -> None:
    """Dipole: |B| at the pole is twice the equatorial value at the same radius, the surface
    equatorial field is ≈ 30 μT (IGRF 2020: 29.8 μT at 6371.2 km), it points north at the
    equator, falls as r⁻³, and is divergence-free (finite differences)."""
    r = R_EARTH_M
    b_eq = dipole_field_t([r, 0.0, 0.0])
    b_pole = dipole_field_t([0.0, 0.0, r])
    assert np.linalg.norm(b_pole) == pytest.approx(2 * np.linalg.norm(b_eq), rel=1e-12)
    assert b_eq[2] > 0 and abs(b_eq[0]) < 1e-20
    assert float(equatorial_field_t(6371.2e3)) == pytest.approx(29.81e-6, rel=2e-3)
    ratio = np.linalg.norm(dipole_field_t([2 * r, 0, 0])) / np.linalg.norm(b_eq)
    assert ratio == pytest.approx(1 / 8, rel=1e-12)
    p = np.array([4.1e6, -3.3e6, 3.9e6])
    h = 10.0
    div = sum(
        (dipole_field_t(p + h * e)[i] - dipole_field_t(p - h * e)[i]) / (2 * h)
        for i, e in enumerate(np.eye(3))
    )
    assert abs(div) < 1e-9 * np.linalg.norm(dipole_field_t(p)) / np.linalg.norm(p)


@given(
    st.floats(-1.0, 1.0),
    st.floats(0.0, 2 * math.pi),
    st.floats(0.0, 2 * math.pi),
)
def test_lorentz_force_is_perpendicular_and_opposes_motion(
    sin_lat: float, lon: float, heading: float
) -> None:
    """F = I L × B: perpendicular to the tether (r̂) and to B, magnitude I L |r̂ × B|, and the
    EMF-driven current makes it a drag: F·v ≤ 0 for any position and horizontal velocity."""
    tether = ElectrodynamicTether(1000.0, 0.8)
    cos_lat = math.sqrt(1 - sin_lat**2)
    rhat = np.array([cos_lat * math.cos(lon), cos_lat * math.sin(lon), sin_lat])
    r = (R_EARTH_M + 600e3) * rhat
    east = np.cross([0.0, 0.0, 1.0], rhat)
    east = east / np.linalg.norm(east) if np.linalg.norm(east) > 1e-9 else np.array([0, 1.0, 0])
    north = np.cross(rhat, east)
    v = 7.5e3 * (math.cos(heading) * east + math.sin(heading) * north)
    f = np.array(tether.force_n(tuple(r), tuple(v)))
    b = dipole_field_t(r)
    scale = 0.8 * 1000.0 * np.linalg.norm(b)
    assert abs(f @ rhat) <= 1e-12 * scale
    assert abs(f @ b) <= 1e-12 * scale * np.linalg.norm(b)
    assert np.linalg.norm(f) == pytest.approx(0.8 * 1000.0 * np.linalg.norm(np.cross(rhat, b)))
    assert f @ v <= 1e-12 * scale * 7.5e3


@pytest.mark.parametrize("inclination_deg", [0.0, 51.6, 75.0])
def test_averaged_tether_decay_matches_propagation(inclination_deg: float) -> None:
    """Reference: direct propagation with the vector Lorentz force F = I L × B in the dipole
    field (plus drag): the orbit-averaged EDT decay with the plane-turning law
    sin i a^{1/4} = const (module docstring) gives the same lifetime to 1 % — 3U alone,
    700 km, 500 m, 0.5 A. (With a frozen inclination it would be 2 % off at 51.6° and 18 %
    at 75°.)"""
    atm = get_atmosphere()
    tether = ElectrodynamicTether(500.0, 0.5)
    averaged = float(lifetime_with_tether_s(700e3, BC_BARE, 3.5, atm, tether, inclination_deg))
    run = propagate_lifetime(
        700e3,
        BC_BARE,
        atm,
        tether=tether,
        mass_kg=3.5,
        inclination_deg=inclination_deg,
        rtol=1e-8,
    )
    assert run.reentered
    assert run.lifetime_s == pytest.approx(averaged, rel=0.01)


def test_tether_shortens_lifetime_and_polar_orbit_gets_nothing() -> None:
    """Physics: an EDT adds drag, so lifetime with < without (orders of magnitude for the 3U
    at 700 km); in an untilted dipole B·ĥ = B cos i vanishes for a polar orbit."""
    atm = get_atmosphere()
    tether = ElectrodynamicTether(500.0, 0.5)
    without = float(orbital_lifetime_s(700e3, BC_BARE, atm))
    with_t = float(lifetime_with_tether_s(700e3, BC_BARE, 3.5, atm, tether, 51.6))
    assert with_t < without / 100
    none = float(lifetime_with_tether_s(700e3, BC_BARE, 3.5, atm, None))
    assert none == pytest.approx(without, rel=1e-6)
    polar = float(lifetime_with_tether_s(700e3, BC_BARE, 3.5, atm, tether, 90.0))
    assert polar == pytest.approx(without, rel=1e-6)


def test_inclination_drift_law() -> None:
    """sin i a^{1/4} is constant along the EDT decay; a prograde orbit stays prograde."""
    h = np.array([700e3, 400e3, 100e3])
    inc = ElectrodynamicTether.inclination_deg(h, 700e3, 51.6)
    a = R_EARTH_M + h
    invariant = np.sin(np.radians(inc)) * a**0.25
    np.testing.assert_allclose(invariant, invariant[0], rtol=1e-12)
    assert inc[0] == pytest.approx(51.6) and np.all(np.diff(inc) > 0) and inc[-1] < 90
    retro = ElectrodynamicTether.inclination_deg(h, 700e3, 180.0 - 51.6)
    np.testing.assert_allclose(retro, 180.0 - inc, rtol=1e-12)


def test_tether_decay_rate_units() -> None:
    """Units: da/dt = 2a²F·v/(μm) in m/s; checked against the force computed from F = ILB cos i
    at the node of an equatorial orbit, a factor 2 a² V / (μ m)."""
    tether = ElectrodynamicTether(200.0, 0.3)
    a = R_EARTH_M + 500e3
    v = math.sqrt(3.986004418e14 / a)
    force = 0.3 * 200.0 * float(equatorial_field_t(a))
    expected = -2 * a**2 * force * v / (3.986004418e14 * 2.0)
    assert float(tether.decay_rate_m_s(500e3, 2.0, 0.0)) == pytest.approx(expected, rel=1e-9)


@given(st.floats(allow_nan=True, allow_infinity=True), st.floats(allow_nan=True))
def test_tether_validator(length: float, current: float) -> None:
    """Validator property: length must be finite > 0, current finite ≥ 0; errors name them."""
    ok_len = math.isfinite(length) and length > 0
    ok_cur = math.isfinite(current) and current >= 0
    if ok_len and ok_cur:
        assert ElectrodynamicTether(length, current).length_m == length
    else:
        with pytest.raises(ValueError, match="length_m" if not ok_len else "current_a"):
            ElectrodynamicTether(length, current)
