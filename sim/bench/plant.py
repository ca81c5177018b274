"""``BenchPlant``: the standalone plant of ``sim.devices`` with the module's attitude.

Adds to ``StandalonePlant`` (wheels, thrust, target, radio range) a rigid body with
inertia ``J`` (diagonal, ``inertia_kgm2``) and three wheels along the body axes:

    ḣ_w = τ_w                                   (torque the body exerts on each wheel)
    J ω̇ = −τ_w − ω × (J ω + h_w) + m × b_B      (Euler's equations with wheel momentum)
    q̇_IB = ½ q_IB ⊗ (ω, 0)                      (scalar-last quaternion, ``B`` → ``I``)

with ``h_w = J_w ω_w`` (``ω_w`` the wheel speed relative to the body; the body-rate part
of the wheel momentum, J_w ω ≈ 1e-7 N·m·s, is neglected, as in ``StandalonePlant``).
Without a dipole, the inertial angular momentum ``H_I = R_IB (J ω + h_w)`` is conserved
exactly by these equations (the test's reference). The field ``b_I_t`` and the Sun
``sun_I`` are fixed in ``I`` and seen rotating in ``B``. RK4 with the inputs held over
each ``advance`` (zero-order hold, like the emulators push them).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sim.devices.plant import StandalonePlant


def rotation_IB(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) ``R_IB`` of the unit quaternion ``q`` = (x, y, z, w): v_I =
    R_IB v_B (the same as ``scipy.spatial.transform.Rotation.from_quat(q).as_matrix()``)."""
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for 3-vectors (``np.cross`` costs ~10× more on size-3 arrays)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _quat_rate(q: np.ndarray, w: np.ndarray) -> np.ndarray:
    x, y, z, s = q
    p, r, t = w
    vec = [s * p + y * t - z * r, s * r + z * p - x * t, s * t + x * r - y * p]
    return 0.5 * np.array([*vec, -x * p - y * r - z * t])


@dataclass
class BenchPlant(StandalonePlant):
    """``StandalonePlant`` + attitude dynamics (see module docstring). SI units."""

    inertia_kgm2: np.ndarray = field(default_factory=lambda: np.array([2.2e-3, 2.2e-3, 2.2e-3]))
    q_IB: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    b_I_t: np.ndarray = field(default_factory=lambda: np.array([2.0e-5, -1.0e-5, -4.0e-5]))
    sun_I: np.ndarray | None = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))

    def __post_init__(self) -> None:
        self.inertia_kgm2 = np.asarray(self.inertia_kgm2, dtype=float)
        if self.inertia_kgm2.shape != (3,) or not np.all(self.inertia_kgm2 > 0.0):
            raise ValueError(f"inertia_kgm2 = {self.inertia_kgm2!r}: expected 3 values > 0")
        q = np.asarray(self.q_IB, dtype=float)
        n = float(np.linalg.norm(q))
        if q.shape != (4,) or not n > 0.0:
            raise ValueError(f"q_IB = {self.q_IB!r}: expected a non-zero (x, y, z, w)")
        self.q_IB = q / n
        self.w_B = np.asarray(self.w_B, dtype=float).copy()
        self._sync_frames()

    def _sync_frames(self) -> None:
        r_BI = rotation_IB(self.q_IB).T
        self.b_B = r_BI @ self.b_I_t
        self.sun = None if self.sun_I is None else r_BI @ self.sun_I

    def wheel_momentum_B(self) -> np.ndarray:
        """Wheel angular momentum (3,) in ``B``, N·m·s."""
        return self.wheel_inertia_kgm2 * self.wheel_speed

    def angular_momentum_I(self) -> np.ndarray:
        """Total angular momentum (3,) in ``I``, N·m·s."""
        h_B = self.inertia_kgm2 * self.w_B + self.wheel_momentum_B()
        return rotation_IB(self.q_IB) @ h_B

    def _deriv(self, w: np.ndarray, q: np.ndarray, h_w: np.ndarray) -> tuple[np.ndarray, ...]:
        J = self.inertia_kgm2
        torque = -self.wheel_torque - _cross(w, J * w + h_w)
        if self.dipole_am2.any():
            b_B = rotation_IB(q / np.linalg.norm(q)).T @ self.b_I_t
            torque = torque + _cross(self.dipole_am2, b_B)
        return torque / J, _quat_rate(q, w), self.wheel_torque.copy()

    def advance(self, dt_s: float) -> None:
        """Move time on by ``dt_s`` (RK4 for the attitude, inputs held)."""
        if not dt_s >= 0.0:
            raise ValueError(f"dt_s={dt_s!r}: expected >= 0")
        w0, q0, h0 = self.w_B, self.q_IB, self.wheel_momentum_B()
        k1 = self._deriv(w0, q0, h0)
        k2 = self._deriv(w0 + 0.5 * dt_s * k1[0], q0 + 0.5 * dt_s * k1[1], h0 + 0.5 * dt_s * k1[2])
        k3 = self._deriv(w0 + 0.5 * dt_s * k2[0], q0 + 0.5 * dt_s * k2[1], h0 + 0.5 * dt_s * k2[2])
        k4 = self._deriv(w0 + dt_s * k3[0], q0 + dt_s * k3[1], h0 + dt_s * k3[2])
        w = w0 + dt_s / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        q = q0 + dt_s / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        super().advance(dt_s)  # wheels (ω_w += τ/J_w dt, exact for held τ), thrust, time
        self.w_B = w
        self.q_IB = q / np.linalg.norm(q)
        self._sync_frames()

    def truth(self) -> dict[str, Any]:
        """State for the truth log (JSON-able)."""
        return {
            "t_s": self.t,
            "w_B_radps": self.w_B.tolist(),
            "q_IB": self.q_IB.tolist(),
            "wheel_speed_radps": self.wheel_speed.tolist(),
            "wheel_torque_nm": self.wheel_torque.tolist(),
            "delta_v_mps": self.delta_v_mps,
            "mass_kg": self.mass_kg,
            "H_I_nms": self.angular_momentum_I().tolist(),
        }
