"""The latched plant: target + latched modules (+ the wrapped tether's nodes) as one rigid
body carrying the modules' reaction-wheel momenta.

Once every module is latched nothing moves relative to the target except the wheels, so
the tether model (hundreds of stiff segments, µs steps) leaves the plant and six rigid
degrees of freedom plus 3 wheels per module remain, stepped with RK4 at the SITL's own
``dt_s`` (10 ms by default).

State (``I`` frame, composite centre of mass ``X``): ``q`` = q_IT (scalar last), total
angular momentum ``H`` about ``X`` (body + wheels, I), wheel momenta ``hw`` (M, 3) in
each module's ``B``, ``X``, ``V``. Body rate in the target frame ``T``:

    ω_T = J⁻¹ (R_ITᵀ H − Σ_k R_TB,k hw_k),      Ḣ = R_IT τ_T + τ_I,    ḣw_k = τw_k,
    q̇ = ½ q ⊗ (ω_T, 0),                         Ẋ = V,  V̇ = R_IT F_T / m

(J the composite inertia about its centre of mass in ``T``; τ_T, F_T thruster torque and
force held constant in ``T`` over a frame; τ_I the magnetic torque m × B held in ``I``).
Without torques H is conserved exactly and the rotational kinetic energy to RK4's
accuracy (tests: ``tests/sim/sitl/test_rigid.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.spatial.transform import Rotation

from sim.physics.kernels import quat_to_R


@njit(cache=True)
def _R(q: np.ndarray) -> np.ndarray:
    """R_IT (3, 3) from q_IT (x, y, z, w): the plant's ``quat_to_R`` into a new array."""
    R = np.empty((3, 3))
    quat_to_R(q, R)
    return R


@njit(cache=True)
def _deriv(q, H, hw, Jinv, R_TB, tau_T, tau_I, dq, dH):
    R = _R(q)
    hb = R.T @ H
    for k in range(hw.shape[0]):
        hb -= R_TB[k] @ hw[k]
    w = Jinv @ hb
    x, y, z, s = q[0], q[1], q[2], q[3]
    dq[0] = 0.5 * (s * w[0] + y * w[2] - z * w[1])
    dq[1] = 0.5 * (s * w[1] + z * w[0] - x * w[2])
    dq[2] = 0.5 * (s * w[2] + x * w[1] - y * w[0])
    dq[3] = -0.5 * (x * w[0] + y * w[1] + z * w[2])
    dH[:] = R @ tau_T + tau_I


@njit(cache=True)
def rk4_steps(n, h, q, H, hw, X, V, Jinv, R_TB, mass, F_T, tau_T, tau_I, tw):
    """``n`` RK4 steps of ``h`` seconds, in place (see the module docstring)."""
    kq = np.empty((4, 4))
    kH = np.empty((4, 3))
    hw0 = hw.copy()
    for _ in range(n):
        q0 = q.copy()
        H0 = H.copy()
        hw0[:] = hw
        X0 = X.copy()
        V0 = V.copy()
        aV = np.zeros(3)
        for s in range(4):
            c = 0.0 if s == 0 else (0.5 if s < 3 else 1.0)
            qs = q0 + c * h * kq[s - 1] if s > 0 else q0
            Hs = H0 + c * h * kH[s - 1] if s > 0 else H0
            hws = hw0 + (c * h) * tw
            dq = kq[s]
            dH = kH[s]
            _deriv(qs, Hs, hws, Jinv, R_TB, tau_T, tau_I, dq, dH)
        for a in range(4):
            q[a] = q0[a] + h / 6.0 * (kq[0, a] + 2.0 * kq[1, a] + 2.0 * kq[2, a] + kq[3, a])
        for a in range(3):
            H[a] = H0[a] + h / 6.0 * (kH[0, a] + 2.0 * kH[1, a] + 2.0 * kH[2, a] + kH[3, a])
        nq = np.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
        for a in range(4):
            q[a] /= nq
        hw[:] = hw0 + h * tw
        # translation: force constant in T, attitude at the step's midpoint
        qm = 0.5 * (q0 + q)
        qm /= np.sqrt((qm**2).sum())
        aV[:] = _R(qm) @ F_T / mass
        X[:] = X0 + h * V0 + 0.5 * h * h * aV
        V[:] = V0 + h * aV


@njit(cache=True)
def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for two (3,) arrays (np.cross costs ~10 µs a call on small vectors)."""
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit(cache=True)
def body_rate(q, H, hw, Jinv, R_TB):
    """ω_T (3,) of the assembly (see the module docstring)."""
    R = _R(q)
    hb = R.T @ H
    for k in range(hw.shape[0]):
        hb -= R_TB[k] @ hw[k]
    return Jinv @ hb


@njit(cache=True)
def assembly_loads(R_IT, R_TB, p_T, c_T, F_B, tau_B, m_B, b_I):
    """(F_T, τ_T, τ_I) of the assembly from each module's thrust F_B (M, 3), thruster
    torque τ_B (M, 3) and dipole m_B (M, 3) in its ``B``, field ``b_I``."""
    F_T = np.zeros(3)
    tau_T = np.zeros(3)
    tau_I = np.zeros(3)
    for k in range(F_B.shape[0]):
        f = R_TB[k] @ F_B[k]
        F_T += f
        tau_T += cross3(p_T[k] - c_T, f) + R_TB[k] @ tau_B[k]
        tau_I += cross3(R_IT @ (R_TB[k] @ m_B[k]), b_I)
    return F_T, tau_T, tau_I


@dataclass
class Body:
    """A part of the assembly: mass (kg), principal inertia (3,) in its own frame, centre
    ``p_T`` (3,) relative to the target's centre of mass in ``T``, attitude ``q_TB``."""

    mass: float
    inertia: np.ndarray
    p_T: np.ndarray
    q_TB: np.ndarray


class RigidAssembly:
    """Target + latched modules + point masses (tether nodes), rigidly joined.

    ``modules``: one ``Body`` per latched module (keeping the plant's module order);
    ``points``: (K, 4) rows (mass, p_T) of extra point masses.
    """

    def __init__(
        self,
        target: Body,
        modules: list[Body],
        points: np.ndarray,
        q_IT: np.ndarray,
        r_I: np.ndarray,
        v_I: np.ndarray,
        H_I: np.ndarray,
        hw_B: np.ndarray,
    ) -> None:
        self.target, self.modules, self.points = target, modules, points
        self._mass_properties()
        self.q = np.asarray(q_IT, dtype=float).copy()
        self.H = np.asarray(H_I, dtype=float).copy()
        self.hw = np.asarray(hw_B, dtype=float).reshape(len(modules), 3).copy()
        self.X = np.asarray(r_I, dtype=float) + Rotation.from_quat(self.q).apply(self.c_T)
        self.V = np.asarray(v_I, dtype=float).copy()

    def _mass_properties(self) -> None:
        """Mass, composite centre ``c_T``, inertia ``J_T`` (and inverse) about it, the
        modules' ``R_TB`` and ``p_T``, from the bodies and point masses."""
        bodies = [self.target, *self.modules]
        points = self.points
        m_pts = points[:, 0] if len(points) else np.zeros(0)
        self.mass = float(sum(b.mass for b in bodies) + m_pts.sum())
        com = sum(b.mass * b.p_T for b in bodies) + (m_pts[:, None] * points[:, 1:]).sum(axis=0)
        self.c_T = np.asarray(com / self.mass, dtype=float)  # composite COM from target COM
        J = np.zeros((3, 3))
        eye = np.eye(3)
        for b in bodies:
            R = Rotation.from_quat(b.q_TB).as_matrix()
            d = b.p_T - self.c_T
            J += R @ np.diag(b.inertia) @ R.T + b.mass * (d @ d * eye - np.outer(d, d))
        for m, *p in points:
            d = np.asarray(p) - self.c_T
            J += m * (d @ d * eye - np.outer(d, d))
        self.J_T = J
        self.Jinv = np.linalg.inv(J)
        M = len(self.modules)
        self.R_TB = np.array([Rotation.from_quat(b.q_TB).as_matrix() for b in self.modules])
        self.R_TB = self.R_TB.reshape(M, 3, 3)
        self.p_T = np.array([b.p_T for b in self.modules], dtype=float).reshape(M, 3)

    def move_module(self, k: int, p_T: np.ndarray, R_TB: np.ndarray) -> None:
        """Module ``k`` re-seated at ``p_T`` (3,) with attitude ``R_TB`` (3, 3) (a crawl
        step): an internal motion, so the centre of mass ``X``, its velocity and the
        angular momentum ``H`` are kept; the composite inertia and centre follow, and with
        them the body rate and the target's place about ``X``."""
        b = self.modules[k]
        self.modules[k] = Body(b.mass, b.inertia, np.asarray(p_T, dtype=float).copy(),
                               Rotation.from_matrix(R_TB).as_quat())  # fmt: skip
        self._mass_properties()

    def R_IT(self) -> np.ndarray:
        """Rotation T → I (3, 3)."""
        return _R(self.q)

    def w_T(self) -> np.ndarray:
        """Body rate (3,), rad/s, in ``T``."""
        return body_rate(self.q, self.H, self.hw, self.Jinv, self.R_TB)

    def target_r_I(self) -> np.ndarray:
        """Target centre of mass in ``I``."""
        return self.X - self.R_IT() @ self.c_T

    def module_x_I(self, k: int) -> np.ndarray:
        """Centre of latched module ``k`` in ``I``."""
        return self.X + self.R_IT() @ (self.modules[k].p_T - self.c_T)

    def step(
        self,
        n: int,
        h: float,
        F_T: np.ndarray,
        tau_T: np.ndarray,
        tau_I: np.ndarray,
        wheel_torque: np.ndarray,
    ) -> None:
        """``n`` RK4 steps of ``h`` s with the held inputs (see the module docstring)."""
        rk4_steps(n, h, self.q, self.H, self.hw, self.X, self.V, self.Jinv, self.R_TB,
                  self.mass, F_T, tau_T, tau_I, wheel_torque)  # fmt: skip

    def kinetic_energy_j(self) -> float:
        """Rotational kinetic energy of the rigid body (wheels' own spin excluded), J."""
        w = self.w_T()
        return float(0.5 * w @ self.J_T @ w)
