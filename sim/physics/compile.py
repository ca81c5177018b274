"""Compile a validated scene once into an immutable ``Model`` and its initial ``Data``.

What is compiled in: only the force models the scene needs. Each optional model gets an
estimate of its effect over the horizon; a model set to ``auto`` whose effect is below
``scene.tolerance_m`` is left out, and every model not compiled in is reported in
``Model.report.left_out`` with the reason and the position-error bound it costs.

``compile_scene`` chains small builders, one job each: ``topology`` (tree, elimination
order), ``point_masses``, ``tether_segments`` (rest length, stiffness, damping),
``module_geometry``, ``drag``, ``force_models``, ``target_geometry``,
``contact_constants``, ``step`` (the stability limit and substeps) and
``initial_data``.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from scipy.spatial.transform import Rotation

from sim.atmosphere import get_atmosphere
from sim.physics import kernels as K  # noqa: N812 (a namespace of constants)
from sim.physics.contact.box_features import feature_capacity
from sim.physics.contact.params import ContactParams
from sim.physics.contact.polyhedron import compile_polyhedron
from sim.physics.contact.queries import INSIDE_TOL_REL
from sim.physics.model import (
    Actuators,
    ContactConstants,
    Data,
    FloatArray,
    ForceModels,
    IntArray,
    KernelModel,
    Model,
    Report,
)
from sim.physics.stability import ExplicitTerms
from sim.physics.stability import limits as step_limits
from sim.scenes.schema import Scene

METHOD_IDS = {
    "symplectic_euler": K.SYMPLECTIC_EULER,
    "implicit_euler": K.IMPLICIT_EULER,
    "rk4": K.RK4,
}
TARGET_IDS = {"none": K.TARGET_NONE, "kinematic": K.TARGET_KINEMATIC, "dynamic": K.TARGET_DYNAMIC}


class StepLimitError(ValueError):
    """A step above the integrator's computed stability limit (bad input: exit 2)."""


class Topology(NamedTuple):
    """The point tree: N nodes (hub 0, arms outward), then M module points."""

    n_nodes: int
    n_modules: int
    parent: IntArray  # (P,) -1 for the hub
    point_body: IntArray  # (P,) module index or -1
    elim_order: IntArray  # (P-1,) deepest first


class Segments(NamedTuple):
    l0: FloatArray  # (P,) m
    k: FloatArray  # (P,) N/m
    d: FloatArray  # (P,) N s/m
    damping_on: bool


class ModuleGeometry(NamedTuple):
    attach_B: FloatArray  # (M, 3) m
    inertia_B: FloatArray  # (M, 3) kg m²
    box_B: FloatArray  # (8, 3) m


class TargetGeometry(NamedTuple):
    normals: FloatArray
    offsets: FloatArray
    vertices: FloatArray
    edges: IntArray
    bounding_radius: float
    inertia: FloatArray  # (3,) kg m²


class Drag(NamedTuple):
    on: bool
    factor: float  # ρ d c_d / 4 (kg/m²), 0 when left out
    air_velocity_I: FloatArray
    entry: dict[str, Any]  # the report entry: force per node, error bound, density


class Step(NamedTuple):
    method: int
    dt_s: float
    substeps: int
    limits: dict[str, float]


def air_density(altitude_m: float, model: str, activity: str) -> tuple[float, str]:
    """Density (kg/m³) and where it came from (``sim.atmosphere``)."""
    rho = float(np.asarray(get_atmosphere(model, activity).density(altitude_m)))
    return rho, f"sim.atmosphere {model} ({activity})"


def topology(arms: int, nodes_per_arm: int) -> Topology:
    """Star tree: arm a's nodes 1 + a n … (a+1) n hang hub-outward, module N + a last."""
    N = 1 + arms * nodes_per_arm
    P = N + arms
    parent = np.full(P, -1, dtype=np.int64)
    point_body = np.full(P, -1, dtype=np.int64)
    for a in range(arms):
        first = 1 + a * nodes_per_arm
        parent[first] = 0
        for j in range(1, nodes_per_arm):
            parent[first + j] = first + j - 1
        parent[N + a] = first + nodes_per_arm - 1
        point_body[N + a] = a
    depth = np.zeros(P, dtype=np.int64)
    for i in range(1, P):
        depth[i] = depth[parent[i]] + 1
    elim_order = np.array(sorted(range(1, P), key=lambda i: (-depth[i], i)), dtype=np.int64)
    return Topology(N, arms, parent, point_body, elim_order)


def point_masses(topo: Topology, segment_mass_kg: float, module_mass_kg: float) -> FloatArray:
    """(P,) kg: each segment's mass split half to each end, the module mass on its point."""
    mass = np.zeros(len(topo.parent))
    for i in range(1, len(mass)):
        mass[i] += 0.5 * segment_mass_kg
        mass[topo.parent[i]] += 0.5 * segment_mass_kg
    mass[topo.n_nodes :] += module_mass_kg
    return mass


def tether_segments(scene: Scene, topo: Topology, mass: FloatArray) -> Segments:
    """Rest length, axial stiffness E A / l0 and damping 2 ζ √(k m_red) per segment."""
    tet, frc = scene.tether, scene.forces
    P = len(mass)
    area = math.pi * tet.diameter_m**2 / 4.0
    seg_l0 = tet.arm_length_m / (tet.nodes_per_arm + 1)
    l0 = np.full(P, seg_l0)
    l0[0] = 1.0
    k = np.full(P, tet.youngs_modulus_pa * area / seg_l0) if frc.tether_elastic else np.zeros(P)
    k[0] = 0.0
    parent = topo.parent
    m_red = np.ones(P)
    m_red[1:] = mass[1:] * mass[parent[1:]] / (mass[1:] + mass[parent[1:]])
    damping_on = frc.tether_damping and tet.damping_ratio > 0.0 and frc.tether_elastic
    d = 2.0 * tet.damping_ratio * np.sqrt(k * m_red) if damping_on else np.zeros(P)
    d[0] = 0.0
    return Segments(l0, k, d, bool(damping_on))


def module_geometry(size_m: float, mass_kg: float, n_modules: int) -> ModuleGeometry:
    """1U cube modules: attachment on the −x face centre, solid-cube inertia, 8 corners."""
    s = size_m
    attach_B = np.tile([-s / 2.0, 0.0, 0.0], (n_modules, 1))
    inertia = np.full((n_modules, 3), mass_kg * s * s / 6.0)
    signs = [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    box_B = np.array(signs, dtype=np.float64) * (s / 2.0)
    return ModuleGeometry(attach_B, inertia, box_B)


def drag(scene: Scene, node_mass_min_kg: float) -> Drag:
    """Drag on the tether nodes, kept iff on, or ``auto`` with ½ (F/m) T² ≥ tolerance."""
    tet, atm, ini = scene.tether, scene.atmosphere, scene.initial
    rho, rho_source = air_density(atm.altitude_m, atm.model, atm.activity)
    air_v = np.array(atm.air_velocity_I_m_s, dtype=np.float64)
    seg_l0 = tet.arm_length_m / (tet.nodes_per_arm + 1)
    v_rel = float(np.linalg.norm(air_v)) + float(np.linalg.norm(ini.velocity_I_m_s))
    v_rel += abs(ini.radial_speed_m_s) + abs(ini.spin_rad_s) * tet.arm_length_m
    f_drag = rho * tet.drag_coefficient * tet.diameter_m * seg_l0 * v_rel**2 / 2.0
    bound = 0.5 * f_drag / node_mass_min_kg * scene.horizon_s**2
    entry = {
        "model": "tether_drag",
        "force_per_node_n": f_drag,
        "error_bound_m": bound,
        "density_kg_m3": rho,
        "density_source": rho_source,
    }
    sw = scene.forces.drag
    on = sw is True or (sw == "auto" and bound >= scene.tolerance_m)
    if not on:
        entry["reason"] = "scene: off" if sw is False else (
            f"auto: ½ (F/m) T² = {bound:.3g} m < tolerance {scene.tolerance_m:.3g} m"
        )  # fmt: skip
    factor = rho * tet.diameter_m * tet.drag_coefficient / 4.0 if on else 0.0
    return Drag(bool(on), factor, air_v, entry)


def force_models(
    scene: Scene, damping_on: bool, drag_: Drag, inputs: Actuators
) -> tuple[ForceModels, list[str], list[dict[str, Any]]]:
    """The force models compiled in, the names of those on and the ``left_out`` entries
    (reason, and the position-error bound where it is an approximation)."""
    frc = scene.forces
    has_target = scene.target.kind != "none"
    thrust_on = frc.thrusters and bool(np.any(inputs.thrust_B) or np.any(inputs.torque_B))
    contact_on = frc.contact and has_target
    modcontact_on = frc.module_contact and has_target
    friction_on = frc.friction and (contact_on or modcontact_on)
    grip_on = frc.grippers and modcontact_on
    models_on: list[str] = []
    left_out: list[dict[str, Any]] = []
    if drag_.on:
        models_on.append("tether_drag")
    else:
        left_out.append(drag_.entry)
    if thrust_on:
        models_on.append("thrusters")
    else:
        left_out.append({"model": "thrusters", "reason": "no thrust input", "error_bound_m": 0.0})
    no_target = "no target" if not has_target else "scene: off"
    for name, on, why in (
        ("tether_elastic", frc.tether_elastic, "scene: off"),
        ("tether_damping", damping_on, "scene: off or damping ratio 0"),
        ("node_contact", contact_on, no_target),
        ("module_contact", modcontact_on, no_target),
        ("friction", friction_on, "no contact" if not (contact_on or modcontact_on) else "off"),
        ("grippers", grip_on, "no module contact" if not modcontact_on else "scene: off"),
    ):
        if on:
            models_on.append(name)
            continue
        entry: dict[str, Any] = {"model": name, "reason": why}
        if name == "tether_damping" or not has_target:
            entry["error_bound_m"] = 0.0  # absent physics, not an approximation
        left_out.append(entry)
    if frc.self_contact:
        models_on.append("self_contact")
    else:
        left_out.append({"model": "self_contact", "reason": "scene: off", "error_bound_m": None})
    fm = ForceModels(
        elastic=bool(frc.tether_elastic), damping=damping_on, drag=drag_.on,
        contact=bool(contact_on), friction=bool(friction_on), module_contact=bool(modcontact_on),
        thrust=thrust_on, grip=bool(grip_on), self_contact=bool(frc.self_contact),
    )  # fmt: skip
    return fm, models_on, left_out


def target_geometry(scene: Scene) -> TargetGeometry:
    """The target's convex hull in T (``compile_polyhedron``) and principal inertia
    (given, else a solid box of the hull's extents); placeholders when there is none."""
    tgt = scene.target
    if tgt.kind == "none":
        return TargetGeometry(
            np.zeros((1, 3)), np.zeros(1), np.zeros((1, 3)), np.zeros((1, 2), dtype=np.int64),
            0.0, np.ones(3),
        )  # fmt: skip
    if tgt.shape == "box":
        h = np.array(tgt.half_extents_m)
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        verts = signs * h
    else:
        verts = np.array(tgt.vertices_T_m, dtype=np.float64)
    poly = compile_polyhedron(verts)
    vertices = np.ascontiguousarray(poly.vertices, dtype=np.float64)
    if tgt.inertia_T_kg_m2 is not None:
        inertia = np.array(tgt.inertia_T_kg_m2, dtype=np.float64)
    else:
        e = vertices.max(axis=0) - vertices.min(axis=0)
        sq = [e[1] ** 2 + e[2] ** 2, e[0] ** 2 + e[2] ** 2, e[0] ** 2 + e[1] ** 2]
        inertia = tgt.mass_kg / 12.0 * np.array(sq)
    return TargetGeometry(
        np.ascontiguousarray(poly.normals, dtype=np.float64),
        np.ascontiguousarray(poly.offsets, dtype=np.float64),
        vertices,
        np.ascontiguousarray(poly.edges, dtype=np.int64),
        float(np.max(np.linalg.norm(poly.vertices, axis=1))),
        inertia,
    )


def contact_constants(scene: Scene) -> tuple[ContactConstants, ContactParams, ContactParams]:
    """The contact scalars, and the node and module ``ContactParams`` the friction solver
    takes (the same numbers: one scene section, two views)."""
    con, mod = scene.contact, scene.modules
    cc = ContactConstants(
        node_stiffness=con.node_stiffness, node_damping=con.node_damping_n_s_m,
        module_stiffness=con.module_stiffness, module_damping=con.module_damping_n_s_m,
        exponent=con.exponent, mu_static=con.mu_static, mu_dynamic=con.mu_dynamic,
        stribeck_speed=con.stribeck_speed_m_s, stribeck_exponent=con.stribeck_exponent,
        tanh_gain=con.tanh_gain_s_m, max_penetration=con.max_penetration_m,
        grip_stiffness=mod.gripper_stiffness_n_m, grip_damping=mod.gripper_damping_n_s_m,
        grip_max_speed=mod.gripper_max_speed_m_s,
    )  # fmt: skip
    cc = ContactConstants(*(float(v) for v in cc))

    def params(stiffness: float, damping: float) -> ContactParams:
        return ContactParams(
            K=stiffness, n=cc.exponent, d_c=damping, mu_s=cc.mu_static, mu_d=cc.mu_dynamic,
            v_s=cc.stribeck_speed, p=cc.stribeck_exponent, k_t=cc.tanh_gain,
        )  # fmt: skip

    return (
        cc,
        params(cc.node_stiffness, cc.node_damping),
        params(cc.module_stiffness, cc.module_damping),
    )


def step(scene: Scene, km: KernelModel, terms: ExplicitTerms) -> Step:
    """The step used: the scene's, or split into equal substeps below the computed
    stability limit when ``integrator.substep``; else ``StepLimitError`` above it."""
    limiting: dict[str, str] = {}
    lim = step_limits(km.mass, km.parent, km.k, km.d, terms, km.contact, km.forces, limiting)
    method = scene.integrator.method
    limit = lim[method]
    dt = scene.integrator.dt_s
    substeps = 1
    if dt > limit:
        if not scene.integrator.substep:
            raise StepLimitError(
                f"integrator.dt_s = {dt:.6g} s exceeds the {method} stability limit "
                f"{limit:.6g} s computed from the model, set by the {limiting[method]} "
                f"(highest tether mode ω = {lim['tether_omega_max_rad_s']:.6g} rad/s, "
                f"ζ = {lim['tether_mode_zeta']:.3g}); use dt_s ≤ {limit:.6g} or set "
                f"integrator.substep = true"
            )
        substeps = math.ceil(dt / (0.999 * limit))
    return Step(METHOD_IDS[method], dt / substeps, substeps, lim)


def _rotation_to(e: np.ndarray) -> np.ndarray:
    """Quaternion (x, y, z, w) whose body x axis is e (unit, in the x–z plane)."""
    by = np.array([0.0, 1.0, 0.0])
    bz = np.cross(e, by)
    return Rotation.from_matrix(np.column_stack([e, by, bz])).as_quat()


def _star(scene: Scene, n_nodes: int, P: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(x (P, 3), radial fraction (P, 3), module attitudes (M, 4)): straight arms in the
    x–z plane at ``arm_angle0_deg`` + 360° a / arms, stretched by ``extension``."""
    tet, ini = scene.tether, scene.initial
    n_arm, arms = tet.nodes_per_arm, tet.arms
    seg_l0 = tet.arm_length_m / (n_arm + 1)
    hub = np.array(ini.hub_position_I_m, dtype=np.float64)
    x = np.zeros((P, 3))
    x[0] = hub
    q = np.zeros((arms, 4))
    total = (n_arm + 1) * seg_l0 * ini.extension + scene.modules.size_m / 2.0
    radial = np.zeros((P, 3))
    for a in range(arms):
        th = math.radians(ini.arm_angle0_deg + 360.0 * a / arms)
        e = np.array([math.cos(th), 0.0, math.sin(th)])
        first = 1 + a * n_arm
        for j in range(n_arm):
            x[first + j] = hub + e * (j + 1) * seg_l0 * ini.extension
            radial[first + j] = e * (j + 1) * seg_l0 * ini.extension / total
        x[n_nodes + a] = hub + e * total
        radial[n_nodes + a] = e
        q[a] = _rotation_to(e)
    return x, radial, q


def initial_data(scene: Scene, km: KernelModel, n_nodes: int, inputs: Actuators) -> Data:
    """The scene's initial state: the star (``_star``) moving at the hub velocity plus
    radial speed and spin (plus the seeded perturbation), modules spinning with it."""
    ini, mod, tgt = scene.initial, scene.modules, scene.target
    P, M = len(km.mass), len(km.inertia_B)
    x, radial, q = _star(scene, n_nodes, P)
    rng = np.random.default_rng(scene.seed)
    v0 = np.array(ini.velocity_I_m_s, dtype=np.float64)
    spin = np.array([0.0, ini.spin_rad_s, 0.0])
    v = v0 + ini.radial_speed_m_s * radial + np.cross(spin, x - x[0])
    if ini.perturbation_m_s > 0.0:
        v += rng.normal(0.0, ini.perturbation_m_s, size=v.shape)
    hw = np.tile(mod.wheel_momentum_B_nms, (M, 1)).astype(np.float64)
    L = np.zeros((M, 3))
    for a in range(M):
        R = Rotation.from_quat(q[a]).as_matrix()
        L[a] = R @ (km.inertia_B[a] * (R.T @ spin) + hw[a])
    w_T = np.radians(np.array(tgt.omega_T_deg_s, dtype=np.float64))
    n_feat = feature_capacity(len(km.vertices), len(km.edges))
    return Data(
        t_s=0.0, x=x, v=v, q=q, L=L, hw=hw, tr=np.zeros(3),
        tv=np.array(tgt.velocity_I_m_s, dtype=np.float64), tq=np.array([0.0, 0.0, 0.0, 1.0]),
        tL=km.target_inertia * w_T, n_e=np.zeros((n_nodes, 3)),
        in_c=np.zeros(n_nodes, dtype=np.int64), n_em=np.zeros((M, 8, 3)),
        in_cm=np.zeros((M, 8), dtype=np.int64), latch=np.zeros((M, 7)),
        # rows: nodes, module corners (8 M), module target-feature contacts
        ccache=np.zeros((n_nodes + 8 * M + M * n_feat, 7)), inputs=inputs,
    )  # fmt: skip


def _inputs(scene: Scene, n_modules: int) -> Actuators:
    """The scene's constant actuator inputs, one row per module."""
    mod = scene.modules
    return Actuators(
        *(np.tile(v, (n_modules, 1)).astype(np.float64)
          for v in (mod.thrust_B_n, mod.torque_B_nm, mod.wheel_torque_B_nm))
    )  # fmt: skip


def _kernel_model(scene: Scene, topo: Topology) -> tuple[KernelModel, Drag, Actuators, Report]:
    tet, mod, tgt = scene.tether, scene.modules, scene.target
    area = math.pi * tet.diameter_m**2 / 4.0
    seg_mass = tet.density_kg_m3 * area * (tet.arm_length_m / (tet.nodes_per_arm + 1))
    mass = point_masses(topo, seg_mass, mod.mass_kg)
    seg = tether_segments(scene, topo, mass)
    geo = module_geometry(mod.size_m, mod.mass_kg, topo.n_modules)
    drag_ = drag(scene, float(mass[: topo.n_nodes].min()))
    inputs = _inputs(scene, topo.n_modules)
    fm, models_on, left_out = force_models(scene, seg.damping_on, drag_, inputs)
    tg = target_geometry(scene)
    cc, prm_node, prm_module = contact_constants(scene)
    km = KernelModel(
        mass=mass, parent=topo.parent, l0=seg.l0, k=seg.k, d=seg.d, point_body=topo.point_body,
        attach_B=geo.attach_B, inertia_B=geo.inertia_B, drag_factor=drag_.factor,
        air_velocity_I=drag_.air_velocity_I, node_radius=tet.diameter_m / 2.0,
        target_kind=TARGET_IDS[tgt.kind], target_mass=tgt.mass_kg, target_inertia=tg.inertia,
        normals=tg.normals, offsets=tg.offsets, vertices=tg.vertices, edges=tg.edges,
        contact_tol=INSIDE_TOL_REL * max(tg.bounding_radius, 1e-3),
        bounding_radius=tg.bounding_radius, box_B=geo.box_B, contact=cc, forces=fm,
        prm_node=prm_node, prm_module=prm_module, elim_order=topo.elim_order,
    )  # fmt: skip
    hold = scene.capture.hold_distance_m
    if hold is None:
        hold = tet.arm_length_m + mod.size_m + tg.bounding_radius
    capture = {
        "wrap_margin_m": scene.capture.wrap_margin_m,
        "wrap_faces": float(scene.capture.wrap_faces),
        "hold_distance_m": hold,
    }
    report = Report(scene.name, scene.integrator.method, scene.integrator.dt_s, 1, {},
                    left_out, models_on, capture)  # fmt: skip
    return km, drag_, inputs, report


def explicit_terms(scene: Scene, km: KernelModel, n_nodes: int) -> ExplicitTerms:
    """The masses, levers and stiffness the explicit step limits come from."""
    s, m = scene.modules.size_m, scene.modules.mass_kg
    lever = math.sqrt(3.0) * s / 2.0
    # module corner effective mass along the worst direction: 1/m + r²/I
    corner_mass = 1.0 / (1.0 / m + lever**2 / km.inertia_B[0, 0])
    return ExplicitTerms(
        node_mass_min=float(km.mass[:n_nodes].min()),
        module_corner_mass=corner_mass,
        module_lever_m=s / 2.0,
        module_inertia_min=float(km.inertia_B.min()),
        last_segment_k=float(km.k[n_nodes]),
    )


def compile_scene(scene: Scene) -> tuple[Model, Data]:
    """The model and initial data of ``scene`` (see module docstring)."""
    if scene.forces.self_contact and scene.integrator.method == "rk4":
        raise ValueError(
            "forces.self_contact = true with integrator.method = 'rk4': tether self-contact "
            "is integrated by symplectic_euler and implicit_euler only; choose one of those"
        )
    tet = scene.tether
    topo = topology(tet.arms, tet.nodes_per_arm)
    km, _drag, inputs, report = _kernel_model(scene, topo)
    st = step(scene, km, explicit_terms(scene, km, topo.n_nodes))
    report = Report(report.name, report.method_name, report.requested_dt_s, st.substeps,
                    st.limits, report.left_out, report.models_on, report.capture)  # fmt: skip
    model = Model(
        n_nodes=topo.n_nodes, n_modules=topo.n_modules, arms=tet.arms,
        nodes_per_arm=tet.nodes_per_arm, kernel=km, method=st.method, dt_s=st.dt_s,
        horizon_s=scene.horizon_s, break_strain=tet.break_strain,
        guard_energy_growth=scene.integrator.guard_energy_growth, report=report,
    )  # fmt: skip
    return model, initial_data(scene, km, topo.n_nodes, inputs)
