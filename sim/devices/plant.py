"""The emulators' window on the plant, and a small standalone plant for tests and benches.

An emulator reads plant state through ``PlantView`` and pushes actuator outputs through
``PlantInputs``. Outputs are zero-order holds: a value set stays until set again, and the
plant integrates it over its own steps. The SITL implements both protocols on the real
plant; ``StandalonePlant`` is a minimal stand-in (rigid wheel speeds, fixed field and
Sun, a kinematic target) with no dependency on ``sim.physics``.

Frames: ``B`` module body, ``C`` camera (pinhole: +z boresight, +x right, +y down),
``T`` target body. Units SI.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from scipy.spatial.transform import Rotation

G0 = 9.80665


class PlantView(Protocol):
    """Plant state an emulator may read."""

    def t_s(self) -> float:
        """Plant time, seconds since scene start."""
        ...

    def w_B_radps(self) -> np.ndarray:
        """Body angular rate (3,), rad/s, in ``B``."""
        ...

    def b_B_t(self) -> np.ndarray:
        """Geomagnetic field (3,), tesla, in ``B``."""
        ...

    def sun_B(self) -> np.ndarray | None:
        """Unit vector to the Sun (3,) in ``B``; None in eclipse."""
        ...

    def wheel_speed_radps(self, axis: int) -> float:
        """Speed of reaction wheel ``axis`` (0, 1, 2: spin axis along x, y, z of ``B``)
        relative to the body, rad/s."""
        ...

    def target_vertices_C_m(self) -> np.ndarray:
        """Vertices (N, 3) of the convex target polyhedron in the camera frame, metres
        (``target_in_camera`` computes them from inertial poses)."""
        ...

    def target_pose_C(self) -> tuple[np.ndarray, np.ndarray]:
        """Target centre ``r_C_m`` (3,) and attitude ``q_CT`` (4,, scalar last)."""
        ...

    def link_range_m(self) -> float:
        """Distance to the radio's counterpart (ground station or peer), metres."""
        ...


class PlantInputs(Protocol):
    """Actuator outputs an emulator pushes into the plant (zero-order holds)."""

    def apply_wheel_torque_nm(self, axis: int, torque_nm: float) -> None:
        """Torque the body exerts on wheel ``axis`` (motor + bearing friction), N·m; the
        body feels the opposite."""
        ...

    def apply_thrust(self, nozzle_thrust_n: np.ndarray, mass_flow_kg_s: float) -> None:
        """Thrust of each nozzle (4,), newtons, and the propellant mass flow, kg/s. Where
        the nozzles sit and point is the plant's geometry (SPEC §2: on the tethered face)."""
        ...

    def apply_dipole_am2(self, m_B_am2: np.ndarray) -> None:
        """Magnetic dipole (3,) produced in ``B``, A·m²."""
        ...

    def set_inflation_pressure_pa(self, pressure_pa: float) -> None:
        """Pressure inside the inflatable drag device, Pa (its deployment state)."""
        ...


class Plant(PlantView, PlantInputs, Protocol):
    """Both sides."""


def target_in_camera(
    vertices_T_m: np.ndarray,
    r_I_target_m: np.ndarray,
    q_IT: np.ndarray,
    r_I_body_m: np.ndarray,
    q_IB: np.ndarray,
    r_B_camera_m: np.ndarray | None = None,
    q_BC: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What a ``PlantView`` needs for the vision board, from inertial poses.

    ``vertices_T_m`` (N, 3) target vertices in its body frame; target at ``r_I_target_m``
    with ``q_IT``; module at ``r_I_body_m`` with ``q_IB``; camera at ``r_B_camera_m`` in the
    module body with ``q_BC`` (default: at the body origin, boresight along +z of B).
    Returns (vertices_C_m (N, 3), r_C_m (3,), q_CT (4,)), quaternions scalar last.
    """
    rot_IT, rot_IB = Rotation.from_quat(q_IT), Rotation.from_quat(q_IB)
    rot_BC = Rotation.from_quat(q_BC if q_BC is not None else [0.0, 0.0, 0.0, 1.0])
    r_B_cam = np.zeros(3) if r_B_camera_m is None else np.asarray(r_B_camera_m, dtype=float)
    rot_CI = (rot_IB * rot_BC).inv()
    r_I_cam = np.asarray(r_I_body_m, dtype=float) + rot_IB.apply(r_B_cam)
    r_C = rot_CI.apply(np.asarray(r_I_target_m, dtype=float) - r_I_cam)
    rot_CT = rot_CI * rot_IT
    return rot_CT.apply(np.asarray(vertices_T_m, dtype=float)) + r_C, r_C, rot_CT.as_quat()


def cube_vertices(edge_m: float) -> np.ndarray:
    """The 8 vertices (8, 3) of a cube of edge ``edge_m`` centred at the origin."""
    h = edge_m / 2.0
    return np.array([[x, y, z] for x in (-h, h) for y in (-h, h) for z in (-h, h)])


@dataclass
class StandalonePlant:
    """A minimal plant implementing ``Plant`` (for tests, benches and demos).

    Wheels: ω̇ = τ / J per axis (explicit Euler over ``advance``). Thrust: along −z of
    ``B`` (the nozzle face), accumulated as ``delta_v_mps`` = ∫ F/m dt with the module
    mass ``mass_kg`` falling by the propellant flow (midpoint mass per step). Target: a
    kinematic polyhedron ``target_vertices_T_m`` at ``target_r_C_m`` with ``target_q_CT``.
    """

    t: float = 0.0
    w_B: np.ndarray = field(default_factory=lambda: np.zeros(3))
    b_B: np.ndarray = field(default_factory=lambda: np.array([2.0e-5, -1.0e-5, -4.0e-5]))
    sun: np.ndarray | None = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    wheel_inertia_kgm2: float = 2.9e-6
    wheel_speed: np.ndarray = field(default_factory=lambda: np.zeros(3))
    wheel_torque: np.ndarray = field(default_factory=lambda: np.zeros(3))
    mass_kg: float = 1.3
    nozzle_thrust_n: np.ndarray = field(default_factory=lambda: np.zeros(4))
    mass_flow_kg_s: float = 0.0
    delta_v_mps: float = 0.0
    dipole_am2: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inflation_pa: float = 0.0
    target_vertices_T_m: np.ndarray = field(default_factory=lambda: cube_vertices(1.15))
    target_r_C_m: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 3.0]))
    target_q_CT: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    range_m: float = 500e3

    # --- PlantView
    def t_s(self) -> float:
        """Plant time, s."""
        return self.t

    def w_B_radps(self) -> np.ndarray:
        """Body rate, rad/s."""
        return self.w_B.copy()

    def b_B_t(self) -> np.ndarray:
        """Field, T."""
        return self.b_B.copy()

    def sun_B(self) -> np.ndarray | None:
        """Sun unit vector or None."""
        return None if self.sun is None else self.sun / np.linalg.norm(self.sun)

    def wheel_speed_radps(self, axis: int) -> float:
        """Wheel speed, rad/s."""
        return float(self.wheel_speed[axis])

    def target_vertices_C_m(self) -> np.ndarray:
        """Target vertices in C, m."""
        rot = Rotation.from_quat(self.target_q_CT)
        return rot.apply(self.target_vertices_T_m) + self.target_r_C_m

    def target_pose_C(self) -> tuple[np.ndarray, np.ndarray]:
        """Target pose in C."""
        return self.target_r_C_m.copy(), self.target_q_CT.copy()

    def link_range_m(self) -> float:
        """Radio range, m."""
        return self.range_m

    # --- PlantInputs
    def apply_wheel_torque_nm(self, axis: int, torque_nm: float) -> None:
        """Hold torque on a wheel."""
        self.wheel_torque[axis] = torque_nm

    def apply_thrust(self, nozzle_thrust_n: np.ndarray, mass_flow_kg_s: float) -> None:
        """Hold thrust and mass flow."""
        self.nozzle_thrust_n = np.asarray(nozzle_thrust_n, dtype=float).copy()
        self.mass_flow_kg_s = float(mass_flow_kg_s)

    def apply_dipole_am2(self, m_B_am2: np.ndarray) -> None:
        """Hold dipole."""
        self.dipole_am2 = np.asarray(m_B_am2, dtype=float).copy()

    def set_inflation_pressure_pa(self, pressure_pa: float) -> None:
        """Inflatable pressure."""
        self.inflation_pa = float(pressure_pa)

    # --- stepping
    def advance(self, dt_s: float) -> None:
        """Move time on by ``dt_s`` with the held inputs."""
        if not dt_s >= 0.0:
            raise ValueError(f"dt_s={dt_s!r}: expected >= 0")
        self.wheel_speed = self.wheel_speed + self.wheel_torque / self.wheel_inertia_kgm2 * dt_s
        thrust = float(np.sum(self.nozzle_thrust_n))
        if thrust > 0.0 or self.mass_flow_kg_s > 0.0:
            dm = self.mass_flow_kg_s * dt_s
            self.delta_v_mps += thrust * dt_s / (self.mass_kg - 0.5 * dm)
            self.mass_kg -= dm
        self.t += dt_s
