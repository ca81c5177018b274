"""Reference propagation (scipy) against the orbit-averaged lifetime."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import ArrayLike, NDArray

from sim.deorbit.atmosphere import get_atmosphere
from sim.deorbit.constants import J2_EARTH, MU_EARTH_M3_S2, OMEGA_EARTH_RAD_S, R_EARTH_M
from sim.deorbit.lifetime import ballistic_coefficient_kg_m2, orbital_lifetime_s
from sim.deorbit.propagate import ScalarDensity, equations_of_motion, propagate_lifetime

BC_DEVICE = ballistic_coefficient_kg_m2(4.0, 0.346, 2.7)


@pytest.mark.parametrize(
    ("model", "altitude_km"), [("exponential", 400.0), ("exponential", 500.0), ("msis", 400.0)]
)
def test_averaged_lifetime_matches_direct_propagation(model: str, altitude_km: float) -> None:
    """Reference: Cartesian two-body + drag integrated by DOP853 (rtol 1e-8) in the same
    atmosphere; SPEC §4 drag-device configuration (4.0 kg, 0.346 m², C_D 2.7), real b_c,
    from 400 and 500 km: the averaged method agrees to 1 % (measured: 0.02-0.15 %)."""
    atm = get_atmosphere(model, "moderate")
    h = altitude_km * 1e3
    numeric = propagate_lifetime(h, BC_DEVICE, atm, rtol=1e-8)
    assert numeric.reentered
    averaged = float(orbital_lifetime_s(h, BC_DEVICE, atm))
    assert numeric.lifetime_s == pytest.approx(averaged, rel=0.01)


def test_propagated_lifetime_scales_with_ballistic_coefficient() -> None:
    """Independent check of lifetime ∝ b_c: the full dynamics (no averaging) at b_c and 2 b_c
    (scaled-up area-to-mass ratio, b_c = 1 and 2 kg/m², for speed) give a ratio of 2 to 1 %."""
    atm = get_atmosphere()
    dens = ScalarDensity(atm)
    one = propagate_lifetime(400e3, 1.0, atm, rtol=1e-8, density=dens).lifetime_s
    two = propagate_lifetime(400e3, 2.0, atm, rtol=1e-8, density=dens).lifetime_s
    assert two / one == pytest.approx(2.0, rel=0.01)


class _CorotationScaled:
    """Exponential atmosphere × (1 ∓ ω a^{3/2}/sqrt(μ))²: the averaged model of drag in an
    atmosphere co-rotating under a pro-/retrograde equatorial orbit (|v_rel| = V ∓ ω a)."""

    name, activity = "exponential-corotation", "moderate"

    def __init__(self, sign: float) -> None:
        self.base = get_atmosphere()
        self.sign = sign

    def density(self, altitude_m: ArrayLike) -> NDArray[np.float64]:
        h = np.asarray(altitude_m, dtype=np.float64)
        a = R_EARTH_M + h
        factor = (1.0 - self.sign * OMEGA_EARTH_RAD_S * a**1.5 / math.sqrt(MU_EARTH_M3_S2)) ** 2
        return self.base.density(h) * factor

    def describe(self) -> dict[str, object]:
        return {"atmosphere": self.name}


@pytest.mark.parametrize(("inclination_deg", "sign"), [(0.0, 1.0), (180.0, -1.0)])
def test_corotating_atmosphere_changes_lifetime_by_relative_speed(
    inclination_deg: float, sign: float
) -> None:
    """Closed form: in an equatorial orbit the co-rotating air moves at ω a along track, so
    the drag scales by (1 ∓ ωa/V)² — prograde lives ~14 % longer, retrograde ~10 % shorter.
    The propagated co-rotating run matches the averaged model with that factor to 1 %
    (b_c = 2 kg/m² for speed)."""
    atm = get_atmosphere()
    run = propagate_lifetime(
        400e3, 2.0, atm, rtol=1e-8, corotating=True, inclination_deg=inclination_deg
    )
    expected = float(orbital_lifetime_s(400e3, 2.0, _CorotationScaled(sign)))
    assert run.lifetime_s == pytest.approx(expected, rel=0.01)
    still = float(orbital_lifetime_s(400e3, 2.0, atm))
    assert (run.lifetime_s > 1.1 * still) if sign > 0 else (run.lifetime_s < 0.92 * still)


def test_j2_acceleration_is_the_gradient_of_the_j2_potential() -> None:
    """Reference: a = -∇Φ, Φ = -μ/r [1 - J2 (R/r)² P2(z/r)], by central finite differences
    (drag off: density 0)."""
    rhs = equations_of_motion(1.0, lambda _h: 0.0, j2=True)

    def phi(p: np.ndarray) -> float:
        r = float(np.linalg.norm(p))
        p2 = 0.5 * (3.0 * (p[2] / r) ** 2 - 1.0)
        return -MU_EARTH_M3_S2 / r * (1.0 - J2_EARTH * (R_EARTH_M / r) ** 2 * p2)

    rng = np.random.default_rng(7)
    for _ in range(5):
        p = rng.normal(size=3)
        p *= (R_EARTH_M + rng.uniform(200e3, 2000e3)) / np.linalg.norm(p)
        acc = np.array(rhs(0.0, np.concatenate([p, np.zeros(3)]))[3:])
        step = 1.0
        grad = np.array([(phi(p + step * e) - phi(p - step * e)) / (2 * step) for e in np.eye(3)])
        np.testing.assert_allclose(acc, -grad, rtol=1e-6)


@pytest.mark.parametrize("inclination_deg", [0.0, 90.0])
def test_j2_with_mean_start_keeps_the_lifetime(inclination_deg: float) -> None:
    """Physics: J2 does not dissipate energy; started on the mean orbit of the same altitude
    the lifetime stays within 2 % of the J2-free run (b_c = 2 kg/m² for speed)."""
    atm = get_atmosphere()
    dens = ScalarDensity(atm)
    with_j2, without = (
        propagate_lifetime(
            400e3, 2.0, atm, j2=j2, rtol=1e-8, inclination_deg=inclination_deg, density=dens
        ).lifetime_s
        for j2 in (True, False)
    )
    assert with_j2 == pytest.approx(without, rel=0.02)


def test_scalar_density_reproduces_the_atmosphere() -> None:
    """The RHS lookup is exact on the atmospheres' own log-linear nodes (module docstring)."""
    for model in ("exponential", "msis"):
        atm = get_atmosphere(model, "high")
        dens = ScalarDensity(atm)
        for h in (100e3, 123.4e3, 400e3, 512.3e3, 799.9e3):
            assert dens(h) == pytest.approx(float(atm.density(h)), rel=1e-9)


def test_bad_propagation_inputs_are_rejected() -> None:
    atm = get_atmosphere()
    with pytest.raises(ValueError, match="altitude_m"):
        propagate_lifetime(90e3, 1.0, atm)
    with pytest.raises(ValueError, match="ballistic_coefficient"):
        propagate_lifetime(400e3, 0.0, atm)
    with pytest.raises(ValueError, match="ballistic_coefficient"):
        propagate_lifetime(400e3, math.nan, atm)
