"""Scene schema: the validated description of one plant run (SPEC.md §3, DESIGN.md).

A scene is a TOML file validated by these pydantic models. Every assumed value of
SPEC.md (marked *(assumed)* there) is a field here with the SPEC value as its default,
never a constant buried in the physics. Units are SI; vectors are in the scene's
inertial frame ``I`` (origin at the target's centre of mass at t = 0; over a capture's
seconds the local orbital frame is treated as inertial) unless the name says ``_B``
(module body frame) or ``_T`` (target body frame). Angular rates at the user edge are
in deg/s (``_deg_s``) and converted at compile time.

Validation errors name the field (pydantic's ``loc``), the value and what was expected.
"""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

Vec3 = tuple[float, float, float]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class TetherSpec(_Strict):
    """Star tether: hub node 0, ``arms`` arms of ``nodes_per_arm`` nodes each.

    Each arm is a chain hub → node 1 … node n → the module's attachment point, so an arm
    has ``nodes_per_arm + 1`` segments of rest length ``arm_length_m / (nodes_per_arm+1)``.
    """

    topology: Literal["star"] = "star"
    arms: int = Field(3, ge=1, le=8)
    nodes_per_arm: int = Field(40, ge=1, le=2000)
    arm_length_m: float = Field(2.0, gt=0.0, le=1000.0)  # (assumed) SPEC §3.1
    diameter_m: float = Field(1.0e-3, gt=0.0, le=0.1)  # (assumed) SPEC §3.1
    youngs_modulus_pa: float = Field(25.0e9, gt=0.0, le=1.0e12)  # Technora, SPEC §3.1
    damping_ratio: float = Field(0.3, ge=0.0, le=10.0)  # SPEC §3.1
    density_kg_m3: float = Field(1390.0, gt=0.0, le=30000.0)  # SPEC §3.1
    drag_coefficient: float = Field(
        2.2, ge=0.0, le=10.0
    )  # (assumed) cylinder in free molecular flow
    # (assumed) strain at which the guard calls the tether broken: Technora's tenacity
    # (≈ 3 GPa) over the SPEC's E = 25 GPa (a braided-rope modulus, below the fibre's 70 GPa)
    break_strain: float = Field(0.12, gt=0.0, le=1.0)


class ModuleSpec(_Strict):
    """The 1U modules at the arm tips (SPEC.md §2, §3.5): boxes with a tethered face.

    Body frame B: the tether attaches on the -x face, at ``(-size/2, 0, 0)``; the
    thruster chip sits on the same face and pushes along +x (away from the tether).
    """

    mass_kg: float = Field(1.3, gt=0.0, le=1.0e4)
    size_m: float = Field(0.10, gt=0.0, le=10.0)
    thrust_B_n: Vec3 = (0.0, 0.0, 0.0)  # constant thruster force input, body frame
    torque_B_nm: Vec3 = (0.0, 0.0, 0.0)  # constant thruster torque input, body frame
    wheel_momentum_B_nms: Vec3 = (0.0, 0.0, 0.0)  # initial reaction-wheel momentum
    wheel_torque_B_nm: Vec3 = (0.0, 0.0, 0.0)  # motor torque on the wheels (body gets -)
    # micro-spine grippers (SPEC §1: each module latches on): a corner touching the target
    # slower than gripper_max_speed_m_s (normal approach) is bonded to the target point it
    # touches by a spring-damper (all three values assumed)
    gripper_stiffness_n_m: float = Field(2.0e4, gt=0.0)
    gripper_damping_n_s_m: float = Field(300.0, ge=0.0)
    gripper_max_speed_m_s: float = Field(20.0, ge=0.0)


class TargetSpec(_Strict):
    """The debris: a rigid convex polyhedron (SPEC.md §3.2, §3.5).

    ``shape = "box"`` uses ``half_extents_m``; ``shape = "polyhedron"`` uses
    ``vertices_T_m`` (its convex hull; the centroid of the vertices should be the
    centre of mass). ``kind``: ``dynamic`` (torque-free rigid body that takes the
    contact reactions: momentum conserved), ``kinematic`` (moves torque-free,
    unaffected by contact), ``none`` (no target).
    """

    kind: Literal["dynamic", "kinematic", "none"] = "dynamic"
    shape: Literal["box", "polyhedron"] = "box"
    half_extents_m: Vec3 = (0.575, 0.575, 0.575)  # SPEC §3.6: 1.15 m cube
    vertices_T_m: list[Vec3] | None = None
    mass_kg: float = Field(300.0, gt=0.0, le=1.0e7)  # (assumed)
    inertia_T_kg_m2: Vec3 | None = None  # principal; None: uniform solid box
    omega_T_deg_s: Vec3 = (0.0, 0.0, 0.0)  # initial body rate
    velocity_I_m_s: Vec3 = (0.0, 0.0, 0.0)

    @field_validator("half_extents_m")
    @classmethod
    def _positive_extents(cls, value: Vec3) -> Vec3:
        if not all(math.isfinite(v) and v > 0.0 for v in value):
            raise ValueError(f"half_extents_m must be three positive lengths, got {value}")
        return value

    @field_validator("inertia_T_kg_m2")
    @classmethod
    def _positive_inertia(cls, value: Vec3 | None) -> Vec3 | None:
        if value is not None:
            a, b, c = value
            if min(value) <= 0.0 or a + b < c or b + c < a or a + c < b:
                raise ValueError(
                    f"inertia_T_kg_m2 must be positive and obey the triangle inequality, "
                    f"got {value}"
                )
        return value

    @model_validator(mode="after")
    def _vertices_for_polyhedron(self) -> TargetSpec:
        if self.shape == "polyhedron" and (self.vertices_T_m is None or len(self.vertices_T_m) < 4):
            raise ValueError(
                "vertices_T_m: a polyhedron target needs at least 4 vertices, "
                f"got {None if self.vertices_T_m is None else len(self.vertices_T_m)}"
            )
        return self


class ContactSpec(_Strict):
    """Hertz normal force with damping and Anderson friction (SPEC.md §3.2, §3.3)."""

    node_stiffness: float = Field(500.0, gt=0.0)  # K, N/m^1.5
    node_damping_n_s_m: float = Field(0.5, ge=0.0)  # d_c
    module_stiffness: float = Field(1.0e7, gt=0.0)  # (assumed, stiffer) N/m^1.5
    module_damping_n_s_m: float = Field(50.0, ge=0.0)  # (assumed)
    exponent: float = Field(1.5, gt=1.0, le=3.0)
    mu_static: float = Field(0.7, ge=0.0, le=5.0)
    mu_dynamic: float = Field(0.5, ge=0.0, le=5.0)
    stribeck_speed_m_s: float = Field(1.0e-3, gt=0.0)
    stribeck_exponent: float = Field(2.0, gt=0.0)
    tanh_gain_s_m: float = Field(1.0e4, gt=0.0)  # kt
    max_penetration_m: float = Field(0.2, gt=0.0)  # physical bound: guard stops beyond

    @model_validator(mode="after")
    def _mu_order(self) -> ContactSpec:
        if self.mu_dynamic > self.mu_static:
            raise ValueError(
                f"mu_dynamic ({self.mu_dynamic}) must not exceed mu_static ({self.mu_static})"
            )
        return self


class ForcesSpec(_Strict):
    """Which force models the scene asks for. ``auto``: on unless the compiler's estimate
    of its effect over the horizon is below ``tolerance_m`` (then left out and reported)."""

    tether_elastic: bool = True
    tether_damping: bool = True
    drag: bool | Literal["auto"] = "auto"
    contact: bool = True
    friction: bool = True
    module_contact: bool = True
    self_contact: bool = False
    thrusters: bool = True
    grippers: bool = True


class AtmosphereSpec(_Strict):
    """Drag environment: density at ``altitude_m``; the air moves at ``air_velocity_I_m_s``
    in the scene frame (minus the orbital velocity of the local orbital frame)."""

    altitude_m: float = Field(500.0e3, ge=80.0e3, le=2000.0e3)
    model: Literal["exponential", "msis"] = "exponential"
    activity: Literal["low", "moderate", "high"] = "moderate"
    air_velocity_I_m_s: Vec3 = (-7612.0, 0.0, 0.0)


class InitialSpec(_Strict):
    """Initial conditions of the star.

    The arms lie straight in the x–z plane of I, arm k along angle
    ``arm_angle0_deg + 360 k / arms`` from +x toward +z, spaced at ``extension`` times
    the rest length (``< 1``: slack). Every point moves at ``velocity_I_m_s`` plus a
    radial speed growing linearly from 0 at the hub to ``radial_speed_m_s`` at the
    modules, plus a spin ``spin_rad_s`` about the hub's y axis, plus a random
    perturbation of standard deviation ``perturbation_m_s`` (seeded).
    """

    hub_position_I_m: Vec3 = (0.0, -3.0, 0.0)
    velocity_I_m_s: Vec3 = (0.0, 15.0, 0.0)  # SPEC §3.6
    extension: float = Field(0.98, gt=0.0, le=1.2)
    arm_angle0_deg: float = 90.0
    radial_speed_m_s: float = Field(0.0, ge=-100.0, le=100.0)
    spin_rad_s: float = Field(0.0, ge=-1000.0, le=1000.0)
    perturbation_m_s: float = Field(0.0, ge=0.0, le=100.0)


class IntegratorSpec(_Strict):
    """Time stepping. ``substep``: a step above the explicit limit is split into equal
    substeps below it (otherwise it is refused with the computed limit)."""

    method: Literal["symplectic_euler", "implicit_euler", "rk4"] = "symplectic_euler"
    dt_s: float = Field(5.0e-6, gt=0.0, le=1.0)
    substep: bool = False
    guard_energy_growth: float = Field(0.05, gt=0.0)  # relative growth of E that stops the run
    chunk_steps: int = Field(0, ge=0)  # steps per guard/output chunk; 0 = from output.samples


class OutputSpec(_Strict):
    samples: int = Field(200, ge=2, le=100000)  # state samples over the horizon
    snapshots: int = Field(6, ge=1, le=50)
    gif_frames: int = Field(60, ge=2, le=1000)


class CaptureSpec(_Strict):
    """What ``captured`` means (see ``sim.physics.capture``)."""

    wrap_margin_m: float = Field(0.05, gt=0.0)
    wrap_faces: int = Field(3, ge=1, le=64)
    hold_distance_m: float | None = Field(None, gt=0.0)  # None: arm length + circumradius


class FlightSpec(_Strict):
    """What the flight software is told by this scene, through its configuration and
    parameters (the SITL passes them on; the flight code never reads a scene):
    ``params`` flight parameter values (``component.NAME`` → value, e.g.
    ``"capture.CAPTURE_RANGE_M" = 3.0``), checked against their declared type and range
    when the modules boot; ``apps``: the app set (``[apps] enabled``), default all."""

    params: dict[str, float | int | bool] = Field(default_factory=dict)
    apps: tuple[str, ...] | None = None

    @field_validator("params")
    @classmethod
    def _names(cls, value: dict[str, Any]) -> dict[str, Any]:
        bad = [k for k in value if k.count(".") != 1 or not all(k.split("."))]
        if bad:
            raise ValueError(f"flight.params {bad}: expected component.NAME")
        return value


class MappingSpec(_Strict):
    """What the mapping phase must achieve (judged by the SITL against the true target):
    ``required_coverage`` of the target's surface area mapped (the goal of issue 17)."""

    required_coverage: float = Field(0.9, ge=0.0, le=1.0)


class Scene(_Strict):
    name: str = Field(min_length=1, max_length=80)
    description: str = ""
    seed: int = Field(0, ge=0)
    horizon_s: float = Field(3.0, gt=0.0, le=1.0e5)
    tolerance_m: float = Field(1.0e-4, gt=0.0)  # position error budget for left-out models
    inertial_frame_note: str = "local orbital frame treated as inertial over the horizon"
    tether: TetherSpec = TetherSpec()
    modules: ModuleSpec = ModuleSpec()
    target: TargetSpec = TargetSpec()
    contact: ContactSpec = ContactSpec()
    forces: ForcesSpec = ForcesSpec()
    atmosphere: AtmosphereSpec = AtmosphereSpec()
    initial: InitialSpec = InitialSpec()
    integrator: IntegratorSpec = IntegratorSpec()
    output: OutputSpec = OutputSpec()
    capture: CaptureSpec = CaptureSpec()
    flight: FlightSpec = FlightSpec()
    mapping: MappingSpec = MappingSpec()

    @field_validator("tolerance_m", "horizon_s")
    @classmethod
    def _finite(cls, value: float) -> float:
        if not math.isfinite(value):
            raise ValueError(f"must be finite, got {value}")
        return value

    @model_validator(mode="after")
    def _consistent(self) -> Scene:
        if self.integrator.dt_s > self.horizon_s:
            raise ValueError(
                f"integrator.dt_s ({self.integrator.dt_s}) exceeds horizon_s ({self.horizon_s})"
            )
        steps = self.horizon_s / self.integrator.dt_s
        if steps > 2.0e9:
            raise ValueError(f"horizon_s / integrator.dt_s = {steps:.3g} steps exceeds 2e9")
        if self.target.kind != "none" and self.target.shape == "box":
            hub = self.initial.hub_position_I_m
            if all(abs(h) < e for h, e in zip(hub, self.target.half_extents_m, strict=True)):
                raise ValueError(
                    f"initial.hub_position_I_m {hub} starts inside the target "
                    f"(half extents {self.target.half_extents_m})"
                )
        return self
