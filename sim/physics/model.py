"""The compiled plant, split as MuJoCo splits ``mjModel``/``mjData``: a ``Model`` compiled
once and never written during a run, and a ``Data`` holding everything that changes
(state, actuator inputs, contact cache). Built by ``sim.physics.compile.compile_scene``.

Shapes: N tether nodes (hub = node 0), M modules, P = N + M points. Point i ≥ 1 hangs
from ``parent[i] < i`` by segment i (rest length ``l0[i]``, stiffness ``k[i]`` = E A / l0,
damping ``d[i]`` = 2 ζ √(k m_red)); a module point's segment ends at its attachment
point ``x + R(q) attach_B``. Index 0 of the segment arrays is unused.

The compiled kernels take the model and the data as two named tuples of arrays
(``Model.kernel`` and ``Data.kernel()``, fields documented on ``KernelModel`` and
``KernelData``): numba compiles a named tuple into a struct of its fields, so the kernels
read ``m.mass`` at the cost of a positional argument (``benchmarks/physics.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from sim.physics.contact.params import ContactParams

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class ForceModels(NamedTuple):
    """Which force models are compiled in (``compile.force_models`` decides)."""

    elastic: bool  # tether segments pull (Kelvin–Voigt spring)
    damping: bool  # tether segment damping
    drag: bool  # aerodynamic drag on the tether nodes
    contact: bool  # tether nodes against the target (Hertz)
    friction: bool  # Anderson friction at every contact
    module_contact: bool  # module corners and target features against each other
    thrust: bool  # actuator forces and torques (``Actuators``) act
    grip: bool  # grippers bond a touching corner (spring–damper to its anchor)
    self_contact: bool  # tether capsules against each other


class ContactConstants(NamedTuple):
    """Scalars of the contact and gripper models (SPEC §3.2, §3.3), SI."""

    node_stiffness: float  # Hertz K of tether nodes, N/m^n
    node_damping: float  # normal damping of nodes, N s/m
    module_stiffness: float  # Hertz K of module corners, N/m^n
    module_damping: float  # N s/m
    exponent: float  # Hertz exponent n
    mu_static: float
    mu_dynamic: float
    stribeck_speed: float  # m/s
    stribeck_exponent: float
    tanh_gain: float  # s/m
    max_penetration: float  # guard bound on any penetration, m
    grip_stiffness: float  # N/m
    grip_damping: float  # N s/m
    grip_max_speed: float  # approach speed below which a gripper bonds, m/s


class KernelModel(NamedTuple):
    """The model as the compiled kernels read it (arrays never written)."""

    mass: FloatArray  # (P,) kg
    parent: IntArray  # (P,) parent point, -1 for the hub
    l0: FloatArray  # (P,) m
    k: FloatArray  # (P,) N/m
    d: FloatArray  # (P,) N s/m
    point_body: IntArray  # (P,) module index or -1
    attach_B: FloatArray  # (M, 3) m
    inertia_B: FloatArray  # (M, 3) kg m²
    drag_factor: float  # ρ d c_d / 4, kg/m²
    air_velocity_I: FloatArray  # (3,) m/s
    node_radius: float  # m
    target_kind: int  # TARGET_NONE | TARGET_KINEMATIC | TARGET_DYNAMIC
    target_mass: float  # kg
    target_inertia: FloatArray  # (3,) kg m², principal, T
    normals: FloatArray  # (F, 3) T
    offsets: FloatArray  # (F,) m
    vertices: FloatArray  # (V, 3) T
    edges: IntArray  # (E, 2)
    contact_tol: float  # m
    bounding_radius: float  # m
    box_B: FloatArray  # (8, 3) module corners, B
    contact: ContactConstants
    forces: ForceModels
    prm_node: ContactParams
    prm_module: ContactParams
    elim_order: IntArray  # (P-1,) tree elimination order, deepest first


class KernelData(NamedTuple):
    """The data as the compiled kernels read and write it (every array written in place).

    Writers: the steppers (``sim.physics.steppers``) advance x … tL; the contact passes
    (``kernels.contact_points``) update n_e, in_c, n_em, in_cm, latch and ccache; the
    caller (``sim.sitl.plant``) sets the actuator inputs between calls."""

    x: FloatArray  # (P, 3) m, I
    v: FloatArray  # (P, 3) m/s
    q: FloatArray  # (M, 4) module attitude, scalar last
    L: FloatArray  # (M, 3) module angular momentum about its centre, I, wheels included
    hw: FloatArray  # (M, 3) wheel momentum, B
    tr: FloatArray  # (3,) target centre, I
    tv: FloatArray  # (3,)
    tq: FloatArray  # (4,) rotates T into I
    tL: FloatArray  # (3,)
    n_e: FloatArray  # (N, 3) remembered contact normal per node, T
    in_c: IntArray  # (N,) 1 while in contact
    n_em: FloatArray  # (M, 8, 3) same per module corner
    in_cm: IntArray  # (M, 8)
    latch: FloatArray  # (M, 7) gripper bond: [latched 0/1, corner in B (3), anchor in T (3)]
    ccache: FloatArray  # (N + 8M + M(V+2E), 7) last force pass: [depth, normal I, lever I]
    thrust_B: FloatArray  # (M, 3) N, actuator input
    torque_B: FloatArray  # (M, 3) N m, actuator input
    wheel_torque_B: FloatArray  # (M, 3) N m, motor torque on the wheels (body gets −)


@dataclass(frozen=True, slots=True)
class Report:
    """What the compile decided, for summaries and messages (never read by kernels)."""

    name: str
    method_name: str
    requested_dt_s: float
    substeps: int
    limits: dict[str, float]
    left_out: list[dict[str, Any]]
    models_on: list[str]
    capture: dict[str, float]


@dataclass(frozen=True, slots=True)
class Model:
    """Compiled scene: topology and sizes, the kernels' arrays (``kernel``), the step, the
    guards and the compile ``report``. Never written during a run."""

    n_nodes: int
    n_modules: int
    arms: int
    nodes_per_arm: int
    kernel: KernelModel
    method: int  # kernels.SYMPLECTIC_EULER | IMPLICIT_EULER | RK4
    dt_s: float  # the step actually used (after substepping)
    horizon_s: float
    break_strain: float
    guard_energy_growth: float
    report: Report

    def __getattr__(self, name: str) -> Any:
        """The kernel arrays by name (``model.mass`` is ``model.kernel.mass``)."""
        try:
            return getattr(object.__getattribute__(self, "kernel"), name)
        except AttributeError:
            raise AttributeError(f"Model has no attribute {name!r}") from None

    @property
    def n_points(self) -> int:
        return self.n_nodes + self.n_modules

    @property
    def name(self) -> str:
        return self.report.name

    def arm_points(self, arm: int) -> IntArray:
        """Point indices of one arm from the hub outward, the module last."""
        start = 1 + arm * self.nodes_per_arm
        nodes = np.arange(start, start + self.nodes_per_arm)
        return np.concatenate([[0], nodes, [self.n_nodes + arm]]).astype(np.int64)


@dataclass(slots=True)
class Actuators:
    """Actuator inputs held over the next steps, B frame of each module."""

    thrust_B: FloatArray  # (M, 3) N
    torque_B: FloatArray  # (M, 3) N m
    wheel_torque_B: FloatArray  # (M, 3) N m

    @classmethod
    def zeros(cls, n_modules: int) -> Actuators:
        return cls(*(np.zeros((n_modules, 3)) for _ in range(3)))


@dataclass(slots=True)
class Data:
    """Everything that changes during a run, SI, frame I (target attitude ``tq`` rotates T
    into I); the arrays are those of ``KernelData`` (shapes there)."""

    t_s: float
    x: FloatArray
    v: FloatArray
    q: FloatArray
    L: FloatArray
    hw: FloatArray
    tr: FloatArray
    tv: FloatArray
    tq: FloatArray
    tL: FloatArray
    n_e: FloatArray
    in_c: IntArray
    n_em: FloatArray
    in_cm: IntArray
    latch: FloatArray
    ccache: FloatArray
    inputs: Actuators
    extra: dict[str, Any] = field(default_factory=dict)

    def kernel(self) -> KernelData:
        """The arrays as the kernels take them (the same arrays: written in place)."""
        u = self.inputs
        return KernelData(
            self.x, self.v, self.q, self.L, self.hw, self.tr, self.tv, self.tq, self.tL,
            self.n_e, self.in_c, self.n_em, self.in_cm, self.latch, self.ccache,
            u.thrust_B, u.torque_B, u.wheel_torque_B,
        )  # fmt: skip

    def copy(self) -> Data:
        """An independent copy: every array (contact cache and inputs included) copied."""
        out = {}
        for f in fields(self):
            val = getattr(self, f.name)
            if isinstance(val, np.ndarray):
                val = val.copy()
            elif isinstance(val, Actuators):
                val = Actuators(*(getattr(val, g.name).copy() for g in fields(Actuators)))
            elif isinstance(val, dict):
                val = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in val.items()}
            out[f.name] = val
        return Data(**out)
