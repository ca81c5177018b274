"""The compiled plant: an immutable ``Model`` (arrays, topology, force models in play) and
a mutable ``State``. Built by ``sim.physics.compile.compile_scene``.

Shapes: N tether nodes (hub = node 0), M modules, P = N + M points. Point i ≥ 1 hangs
from ``parent[i] < i`` by segment i (rest length ``l0[i]``, stiffness ``k[i]`` = E A / l0,
damping ``d[i]`` = 2 ζ √(k m_red)); a module point's segment ends at its attachment
point ``x + R(q) attach_B``. Index 0 of the segment arrays is unused.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True, slots=True)
class Model:
    """Immutable compiled scene. Arrays are read-only by convention (never written)."""

    name: str
    n_nodes: int
    n_modules: int
    arms: int
    nodes_per_arm: int
    mass: FloatArray  # (P,) kg
    parent: IntArray  # (P,) parent point, -1 for the hub
    elim_order: IntArray  # (P-1,) non-root points, deepest first (tree elimination order)
    l0: FloatArray  # (P,) m
    k: FloatArray  # (P,) N/m
    d: FloatArray  # (P,) N s/m
    point_body: IntArray  # (P,) module index or -1
    attach_B: FloatArray  # (M, 3) m, attachment point in module body frame
    inertia_B: FloatArray  # (M, 3) kg m², principal
    thrust_B: FloatArray  # (M, 3) N
    torque_B: FloatArray  # (M, 3) N m
    wheel_torque_B: FloatArray  # (M, 3) N m
    drag_factor: float  # ρ d c_d / 4 (kg/m²), 0 when drag is left out
    air_velocity_I: FloatArray  # (3,) m/s
    node_radius: float  # m
    target_kind: int  # 0 none, 1 kinematic, 2 dynamic
    target_mass: float
    target_inertia: FloatArray  # (3,)
    normals: FloatArray  # (F, 3) target face normals, T
    offsets: FloatArray  # (F,)
    vertices: FloatArray  # (V, 3) T
    edges: IntArray  # (E, 2) polytope edges (vertex indices)
    contact_tol: float  # inside tolerance of the exact point query, m
    prm_node: Any  # sim.physics.contact.params.ContactParams for tether nodes
    prm_module: Any  # ... for module corners
    bounding_radius: float
    box_B: FloatArray  # (8, 3) module corners, B
    cparams: FloatArray  # contact parameters (kernels.C_*)
    flags: NDArray[np.bool_]  # force models on (kernels.F_*)
    break_strain: float
    method: int
    method_name: str
    dt_s: float  # the step actually used (after substepping)
    requested_dt_s: float
    substeps: int
    horizon_s: float
    limits: dict[str, float]
    left_out: list[dict[str, Any]]
    models_on: list[str]
    capture: dict[str, float]
    guard_energy_growth: float

    @property
    def n_points(self) -> int:
        return self.n_nodes + self.n_modules

    def arm_points(self, arm: int) -> IntArray:
        """Point indices of one arm from the hub outward, the module last."""
        start = 1 + arm * self.nodes_per_arm
        nodes = np.arange(start, start + self.nodes_per_arm)
        return np.concatenate([[0], nodes, [self.n_nodes + arm]]).astype(np.int64)


@dataclass(slots=True)
class State:
    """Mutable plant state, SI, frame I (target attitude ``tq`` rotates T into I)."""

    t_s: float
    x: FloatArray  # (P, 3)
    v: FloatArray  # (P, 3)
    q: FloatArray  # (M, 4) module attitude, scalar last
    L: FloatArray  # (M, 3) module angular momentum about its centre, I, wheels included
    hw: FloatArray  # (M, 3) wheel momentum, B
    tr: FloatArray  # (3,)
    tv: FloatArray  # (3,)
    tq: FloatArray  # (4,)
    tL: FloatArray  # (3,)
    n_e: FloatArray  # (N, 3) remembered contact normal per node, T
    in_c: NDArray[np.int64]  # (N,) 1 while in contact
    n_em: FloatArray  # (M, 8, 3) same per module corner
    in_cm: NDArray[np.int64]  # (M, 8)
    latch: FloatArray  # (M, 7) gripper bond: [latched 0/1, corner in B (3), anchor in T (3)]
    # (N + 8M + M(V+2E), 7) scratch of the last force pass: [depth, normal I, lever I (features)]
    ccache: FloatArray
    extra: dict[str, Any] = field(default_factory=dict)

    def copy(self) -> State:
        return replace(
            self,
            **{
                name: getattr(self, name).copy()
                for name in (
                    "x",
                    "v",
                    "q",
                    "L",
                    "hw",
                    "tr",
                    "tv",
                    "tq",
                    "tL",
                    "n_e",
                    "in_c",
                    "n_em",
                    "in_cm",
                    "latch",
                )
            },
        )
