"""``BenchPlant`` attitude dynamics (``sim.bench.plant``).

References: conservation of the inertial angular momentum H_I = R_IB (J ω + h_w) for any
held wheel torques without a dipole (Euler's equations); the closed form of a held wheel
torque τ over T from rest: ω_w = τ T / J_w, and (diagonal J, single axis, no
gyroscopic coupling) ω_body = −τ T / J; the field fixed in I seen rotating in B.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.bench.plant import BenchPlant

torques = st.lists(st.floats(-2e-3, 2e-3), min_size=3, max_size=3)


@settings(max_examples=10, deadline=None)
@given(torques, st.lists(st.floats(-0.05, 0.05), min_size=3, max_size=3))
def test_angular_momentum_conserved(tau: list[float], w0: list[float]) -> None:
    """2 s of held wheel torques, 2 ms RK4 steps: |ΔH_I| ≤ 1e-9 |H| + 1e-12 N·m·s."""
    p = BenchPlant(w_B=np.array(w0), inertia_kgm2=np.array([2.0e-3, 2.5e-3, 3.0e-3]))
    h0 = p.angular_momentum_I()
    for axis, t in enumerate(tau):
        p.apply_wheel_torque_nm(axis, t)
    for _ in range(1000):
        p.advance(2e-3)
    h1 = p.angular_momentum_I()
    scale = max(np.linalg.norm(h0), np.linalg.norm(p.wheel_momentum_B()))
    assert np.linalg.norm(h1 - h0) <= 1e-9 * scale + 1e-12


def test_single_axis_closed_form() -> None:
    """τ on wheel z from rest for 1 s: ω_w = τT/J_w, ω_body,z = −τT/J_z."""
    p = BenchPlant()
    p.apply_wheel_torque_nm(2, 1e-3)
    for _ in range(100):
        p.advance(0.01)
    assert p.wheel_speed[2] == pytest.approx(1e-3 / p.wheel_inertia_kgm2, rel=1e-12)
    assert p.w_B[2] == pytest.approx(-1e-3 / 2.2e-3, rel=1e-9)
    assert np.allclose(p.w_B[:2], 0.0, atol=1e-15)


def test_field_rotates_with_the_body() -> None:
    """A quarter turn about z: b_B = R_BI b_I (the field's x becomes −y in B)."""
    p = BenchPlant(w_B=np.array([0.0, 0.0, np.pi / 2]), b_I_t=np.array([1e-5, 0.0, 0.0]))
    for _ in range(1000):
        p.advance(1e-3)
    assert np.allclose(p.b_B_t(), [0.0, -1e-5, 0.0], atol=1e-12)


def test_bad_parameters_rejected() -> None:
    """Non-positive inertia or a zero quaternion: ValueError naming the field."""
    with pytest.raises(ValueError, match="inertia_kgm2"):
        BenchPlant(inertia_kgm2=np.array([1.0, 0.0, 1.0]))
    with pytest.raises(ValueError, match="q_IB"):
        BenchPlant(q_IB=np.zeros(4))
    with pytest.raises(ValueError, match="dt_s"):
        BenchPlant().advance(-1.0)
