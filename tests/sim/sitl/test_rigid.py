"""The latched plant's rigid assembly (``sim.sitl.rigid``) against conservation laws and
closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim.sitl.rigid import Body, RigidAssembly, assembly_loads, cross3


def _assembly(w_T: np.ndarray, hw: np.ndarray | None = None) -> RigidAssembly:
    target = Body(300.0, np.array([66.0, 70.0, 80.0]), np.zeros(3), np.array([0, 0, 0, 1.0]))
    q1 = Rotation.from_euler("xyz", [0.3, -0.2, 1.0]).as_quat()
    mods = [
        Body(1.3, np.full(3, 0.0022), np.array([0.625, 0.1, 0.0]), q1),
        Body(1.3, np.full(3, 0.0022), np.array([0.0, -0.625, 0.2]), np.array([0, 0, 0, 1.0])),
    ]
    a = RigidAssembly(target, mods, np.array([[0.01, 0.5, 0.5, 0.6]]), np.array([0, 0, 0, 1.0]),
                      np.zeros(3), np.array([0.1, 0.0, 0.0]), np.zeros(3),
                      np.zeros((2, 3)) if hw is None else hw)  # fmt: skip
    a.H = a.R_IT() @ (a.J_T @ w_T)
    return a


def test_torque_free_conserves_momentum_and_energy() -> None:
    """Torque-free rigid body (Euler's equations): H_I constant exactly (Ḣ = 0 is
    integrated exactly by RK4), kinetic energy to RK4's accuracy over 1000 s at 10 ms."""
    a = _assembly(np.radians([1.0, 0.5, 0.2]))
    H0, E0 = a.H.copy(), a.kinetic_energy_j()
    z = np.zeros(3)
    a.step(100_000, 0.01, z, z, z, np.zeros((2, 3)))
    np.testing.assert_allclose(a.H, H0, rtol=0, atol=1e-15)
    assert abs(a.kinetic_energy_j() / E0 - 1.0) < 1e-9


def test_wheel_torque_is_internal() -> None:
    """Wheel motor torques exchange momentum between wheels and body: H_I (body + wheels)
    stays constant, and from rest ω_T = −J⁻¹ Σ R_TB Δh (closed form for a body at rest:
    the body's momentum J ω balances the wheels')."""
    a = _assembly(np.zeros(3))
    tw = np.array([[1e-3, 0.0, -5e-4], [0.0, 2e-3, 0.0]])
    z = np.zeros(3)
    a.step(100, 0.01, z, z, z, tw)  # 1 s: Δh = tw · 1 s
    np.testing.assert_allclose(a.H, 0.0, atol=1e-15)
    expected = -np.linalg.solve(a.J_T, np.einsum("kij,kj->i", a.R_TB, tw * 1.0))
    np.testing.assert_allclose(a.w_T(), expected, rtol=1e-6, atol=1e-12)


def test_constant_external_torque_and_force() -> None:
    """Ḣ = τ_I constant → H = H0 + τ t exactly; V̇ = R F_T / m with R constant at rest
    for a short time → V = V0 + F t / m (to the rotation it picks up, ~1e-9 here)."""
    a = _assembly(np.zeros(3))
    tau_I = np.array([1e-4, -2e-4, 3e-4])
    F = np.array([0.5, 0.0, 0.0])
    V0 = a.V.copy()
    a.step(100, 0.01, F, np.zeros(3), tau_I, np.zeros((2, 3)))
    np.testing.assert_allclose(a.H, tau_I * 1.0, rtol=1e-12)
    np.testing.assert_allclose(a.V, V0 + F / a.mass, rtol=1e-6, atol=1e-8)


def test_composite_inertia_parallel_axis() -> None:
    """Two point masses and a body: J about the common centre of mass equals the
    parallel-axis sum computed independently, and c_T is the mass-weighted centre."""
    target = Body(2.0, np.array([1.0, 1.0, 1.0]), np.zeros(3), np.array([0, 0, 0, 1.0]))
    a = RigidAssembly(target, [], np.array([[1.0, 1.0, 0.0, 0.0], [1.0, -1.0, 0.0, 0.0]]),
                      np.array([0, 0, 0, 1.0]), np.zeros(3), np.zeros(3), np.zeros(3),
                      np.zeros((0, 3)))  # fmt: skip
    np.testing.assert_allclose(a.c_T, 0.0, atol=1e-15)
    np.testing.assert_allclose(np.diag(a.J_T), [1.0, 3.0, 3.0])


@pytest.mark.parametrize("seed", range(5))
def test_loads_and_cross(seed: int) -> None:
    """``cross3`` equals numpy's cross; ``assembly_loads`` equals the sum of r × F,
    rotated thruster torques and (R m) × B written with numpy."""
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=3), rng.normal(size=3)
    np.testing.assert_allclose(cross3(a, b), np.cross(a, b), rtol=1e-14)
    R_IT = Rotation.random(random_state=seed).as_matrix()
    R_TB = Rotation.random(3, random_state=seed + 1).as_matrix()
    p, c = rng.normal(size=(3, 3)), rng.normal(size=3)
    F, tau, m = rng.normal(size=(3, 3)), rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
    b_I = rng.normal(size=3)
    F_T, tau_T, tau_I = assembly_loads(R_IT, R_TB, p, c, F, tau, m, b_I)
    np.testing.assert_allclose(F_T, sum(R_TB[k] @ F[k] for k in range(3)), rtol=1e-12)
    ref_T = sum(np.cross(p[k] - c, R_TB[k] @ F[k]) + R_TB[k] @ tau[k] for k in range(3))
    np.testing.assert_allclose(tau_T, ref_T, rtol=1e-12)
    ref_I = sum(np.cross(R_IT @ R_TB[k] @ m[k], b_I) for k in range(3))
    np.testing.assert_allclose(tau_I, ref_I, rtol=1e-12)
