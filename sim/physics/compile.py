"""Compile a validated scene once into an immutable ``Model`` and an initial ``State``.

What is compiled in: only the force models the scene needs. Each optional model gets an
estimate of its effect over the horizon; a model set to ``auto`` whose effect is below
``scene.tolerance_m`` is left out, and every model not compiled in is reported in
``Model.left_out`` with the reason and the position-error bound it costs.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sim.physics import kernels as K  # noqa: N812 (a namespace of constants)
from sim.physics.contact.box_features import feature_capacity
from sim.physics.contact.params import ContactParams
from sim.physics.contact.queries import INSIDE_TOL_REL
from sim.physics.model import Model, State
from sim.physics.stability import limits as step_limits
from sim.scenes.schema import Scene

METHOD_IDS = {
    "symplectic_euler": K.SYMPLECTIC_EULER,
    "implicit_euler": K.IMPLICIT_EULER,
    "rk4": K.RK4,
}


class StepLimitError(ValueError):
    """A step above the integrator's computed stability limit (bad input: exit 2)."""


def air_density(altitude_m: float, model: str, activity: str) -> tuple[float, str]:
    """Density (kg/m³) from ``sim.deorbit.atmosphere`` when available, else our table."""
    try:
        from sim.deorbit.atmosphere import get_atmosphere
    except ImportError:
        from sim.physics.atmosphere_table import density

        return density(altitude_m, activity), f"sim.physics.atmosphere_table ({activity})"
    rho = float(np.asarray(get_atmosphere(model, activity).density(altitude_m)))
    return rho, f"sim.deorbit.atmosphere {model} ({activity})"


def _polyhedron(scene: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """(normals, offsets, vertices, edges, bounding radius) of the target, T frame, from
    ``sim.physics.contact.polyhedron.compile_polyhedron`` (the convex hull)."""
    tgt = scene.target
    if tgt.shape == "box":
        h = np.array(tgt.half_extents_m)
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        verts = signs * h
    else:
        verts = np.array(tgt.vertices_T_m, dtype=np.float64)
    from sim.physics.contact.polyhedron import compile_polyhedron

    poly = compile_polyhedron(verts)
    return (
        np.ascontiguousarray(poly.normals),
        np.ascontiguousarray(poly.offsets),
        np.ascontiguousarray(poly.vertices),
        np.ascontiguousarray(poly.edges, dtype=np.int64),
        float(np.max(np.linalg.norm(poly.vertices, axis=1))),
    )


def _rotation_to(e: np.ndarray) -> np.ndarray:
    """Quaternion (x, y, z, w) whose body x axis is e (unit, in the x–z plane)."""
    from scipy.spatial.transform import Rotation

    by = np.array([0.0, 1.0, 0.0])
    bz = np.cross(e, by)
    return Rotation.from_matrix(np.column_stack([e, by, bz])).as_quat()


def compile_scene(scene: Scene) -> tuple[Model, State]:
    """The model and initial state of ``scene`` (see module docstring)."""
    from scipy.spatial.transform import Rotation

    tet, mod, tgt, con, frc = scene.tether, scene.modules, scene.target, scene.contact, scene.forces
    if frc.self_contact and scene.integrator.method == "rk4":
        raise ValueError(
            "forces.self_contact = true with integrator.method = 'rk4': tether self-contact "
            "is integrated by symplectic_euler and implicit_euler only; choose one of those"
        )
    A = math.pi * tet.diameter_m**2 / 4.0
    n_arm = tet.nodes_per_arm
    arms = tet.arms
    N = 1 + arms * n_arm
    M = arms
    P = N + M
    seg_l0 = tet.arm_length_m / (n_arm + 1)
    seg_mass = tet.density_kg_m3 * A * seg_l0
    parent = np.full(P, -1, dtype=np.int64)
    point_body = np.full(P, -1, dtype=np.int64)
    for a in range(arms):
        first = 1 + a * n_arm
        parent[first] = 0
        for j in range(1, n_arm):
            parent[first + j] = first + j - 1
        parent[N + a] = first + n_arm - 1
        point_body[N + a] = a
    depth = np.zeros(P, dtype=np.int64)
    for i in range(1, P):
        depth[i] = depth[parent[i]] + 1
    elim_order = np.array(sorted(range(1, P), key=lambda i: (-depth[i], i)), dtype=np.int64)
    mass = np.zeros(P)
    for i in range(1, P):
        mass[i] += 0.5 * seg_mass
        mass[parent[i]] += 0.5 * seg_mass
    mass[N:] += mod.mass_kg
    l0 = np.full(P, seg_l0)
    l0[0] = 1.0
    k = np.full(P, tet.youngs_modulus_pa * A / seg_l0) if frc.tether_elastic else np.zeros(P)
    k[0] = 0.0
    m_red = np.ones(P)
    m_red[1:] = mass[1:] * mass[parent[1:]] / (mass[1:] + mass[parent[1:]])
    damping_on = frc.tether_damping and tet.damping_ratio > 0.0 and frc.tether_elastic
    d = 2.0 * tet.damping_ratio * np.sqrt(k * m_red) if damping_on else np.zeros(P)
    d[0] = 0.0

    s = mod.size_m
    attach_B = np.tile([-s / 2.0, 0.0, 0.0], (M, 1))
    inertia_mod = np.full((M, 3), mod.mass_kg * s * s / 6.0)
    box_B = np.array(
        [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64
    ) * (s / 2.0)

    left_out: list[dict[str, Any]] = []
    models_on: list[str] = []
    horizon = scene.horizon_s
    has_target = tgt.kind != "none"
    m_node_min = float(mass[:N].min())

    # --- drag: estimate the per-node force and the displacement it would cause
    rho, rho_source = air_density(
        scene.atmosphere.altitude_m, scene.atmosphere.model, scene.atmosphere.activity
    )
    air_v = np.array(scene.atmosphere.air_velocity_I_m_s, dtype=np.float64)
    v_rel = float(np.linalg.norm(air_v)) + float(np.linalg.norm(scene.initial.velocity_I_m_s))
    v_rel += abs(scene.initial.radial_speed_m_s) + abs(scene.initial.spin_rad_s) * tet.arm_length_m
    f_drag = rho * tet.drag_coefficient * tet.diameter_m * seg_l0 * v_rel**2 / 2.0
    bound_drag = 0.5 * f_drag / m_node_min * horizon**2
    drag_entry = {
        "model": "tether_drag",
        "force_per_node_n": f_drag,
        "error_bound_m": bound_drag,
        "density_kg_m3": rho,
        "density_source": rho_source,
    }
    drag_on = frc.drag is True or (frc.drag == "auto" and bound_drag >= scene.tolerance_m)
    if drag_on:
        models_on.append("tether_drag")
    else:
        reason = "scene: off" if frc.drag is False else (
            f"auto: ½ (F/m) T² = {bound_drag:.3g} m < tolerance {scene.tolerance_m:.3g} m"
        )  # fmt: skip
        left_out.append({**drag_entry, "reason": reason})
    drag_factor = rho * tet.diameter_m * tet.drag_coefficient / 4.0 if drag_on else 0.0

    thrust = np.tile(mod.thrust_B_n, (M, 1)).astype(np.float64)
    torque = np.tile(mod.torque_B_nm, (M, 1)).astype(np.float64)
    wheel_tq = np.tile(mod.wheel_torque_B_nm, (M, 1)).astype(np.float64)
    thrust_on = frc.thrusters and bool(np.any(thrust) or np.any(torque))
    if not thrust_on:
        left_out.append({"model": "thrusters", "reason": "no thrust input", "error_bound_m": 0.0})
    else:
        models_on.append("thrusters")
    contact_on = frc.contact and has_target
    modcontact_on = frc.module_contact and has_target
    friction_on = frc.friction and (contact_on or modcontact_on)
    grip_on = frc.grippers and modcontact_on
    for name, on, why in (
        ("tether_elastic", frc.tether_elastic, "scene: off"),
        ("tether_damping", damping_on, "scene: off or damping ratio 0"),
        ("node_contact", contact_on, "no target" if not has_target else "scene: off"),
        ("module_contact", modcontact_on, "no target" if not has_target else "scene: off"),
        ("friction", friction_on, "no contact" if not (contact_on or modcontact_on) else "off"),
        ("grippers", grip_on, "no module contact" if not modcontact_on else "scene: off"),
    ):
        if on:
            models_on.append(name)
        else:
            entry: dict[str, Any] = {"model": name, "reason": why}
            if name == "tether_damping" or not has_target:
                entry["error_bound_m"] = 0.0  # absent physics, not an approximation
            left_out.append(entry)
    if frc.self_contact:
        models_on.append("self_contact")
    else:
        left_out.append({"model": "self_contact", "reason": "scene: off", "error_bound_m": None})

    # --- target
    kind_id = {"none": K.TARGET_NONE, "kinematic": K.TARGET_KINEMATIC, "dynamic": K.TARGET_DYNAMIC}
    if has_target:
        normals, offsets, verts, edges, brad = _polyhedron(scene)
        if tgt.inertia_T_kg_m2 is not None:
            t_inertia = np.array(tgt.inertia_T_kg_m2, dtype=np.float64)
        else:
            ext = verts.max(axis=0) - verts.min(axis=0)
            t_inertia = (
                tgt.mass_kg
                / 12.0
                * np.array(
                    [
                        ext[1] ** 2 + ext[2] ** 2,
                        ext[0] ** 2 + ext[2] ** 2,
                        ext[0] ** 2 + ext[1] ** 2,
                    ]
                )
            )
    else:
        normals, offsets = np.zeros((1, 3)), np.zeros(1)
        verts, brad, t_inertia = np.zeros((1, 3)), 0.0, np.ones(3)
        edges = np.zeros((1, 2), dtype=np.int64)

    cparams = np.zeros(14)
    cparams[K.C_KN] = con.node_stiffness
    cparams[K.C_DN] = con.node_damping_n_s_m
    cparams[K.C_KM] = con.module_stiffness
    cparams[K.C_DM] = con.module_damping_n_s_m
    cparams[K.C_EXP] = con.exponent
    cparams[K.C_MUS] = con.mu_static
    cparams[K.C_MUD] = con.mu_dynamic
    cparams[K.C_VS] = con.stribeck_speed_m_s
    cparams[K.C_P] = con.stribeck_exponent
    cparams[K.C_KT] = con.tanh_gain_s_m
    cparams[K.C_MAXPEN] = con.max_penetration_m
    cparams[K.C_GK] = mod.gripper_stiffness_n_m
    cparams[K.C_GD] = mod.gripper_damping_n_s_m
    cparams[K.C_GV] = mod.gripper_max_speed_m_s
    flags = np.zeros(9, dtype=np.bool_)
    flags[K.F_SELF] = frc.self_contact
    flags[K.F_ELASTIC] = frc.tether_elastic
    flags[K.F_DAMPING] = damping_on
    flags[K.F_DRAG] = drag_on
    flags[K.F_CONTACT] = contact_on
    flags[K.F_FRICTION] = friction_on
    flags[K.F_MODCONTACT] = modcontact_on
    flags[K.F_THRUST] = thrust_on
    flags[K.F_GRIP] = grip_on

    # module corner effective mass along the worst direction: 1/m + r²/I
    lever = math.sqrt(3.0) * s / 2.0
    corner_mass = 1.0 / (1.0 / mod.mass_kg + lever**2 / inertia_mod[0, 0])
    limiting: dict[str, str] = {}
    lim = step_limits(
        mass=mass,
        parent=parent,
        k=k,
        d=d,
        node_mass_min=m_node_min,
        module_corner_mass=corner_mass,
        module_lever_m=s / 2.0,
        module_inertia_min=float(inertia_mod.min()),
        last_segment_k=float(k[N]),
        contact_on=contact_on,
        module_contact_on=modcontact_on,
        friction_on=friction_on,
        cparams={
            "max_penetration_m": con.max_penetration_m,
            "exponent": con.exponent,
            "node_stiffness": con.node_stiffness,
            "node_damping": con.node_damping_n_s_m,
            "module_stiffness": con.module_stiffness,
            "module_damping": con.module_damping_n_s_m,
            "mu_static": con.mu_static,
            "tanh_gain": con.tanh_gain_s_m,
        },
        limiting=limiting,
    )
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
    dt_used = dt / substeps

    hold = scene.capture.hold_distance_m
    if hold is None:
        hold = tet.arm_length_m + s + brad
    model = Model(
        name=scene.name,
        n_nodes=N,
        elim_order=elim_order,
        n_modules=M,
        arms=arms,
        nodes_per_arm=n_arm,
        mass=mass,
        parent=parent,
        l0=l0,
        k=k,
        d=d,
        point_body=point_body,
        attach_B=attach_B,
        inertia_B=inertia_mod,
        thrust_B=thrust,
        torque_B=torque,
        wheel_torque_B=wheel_tq,
        drag_factor=drag_factor,
        air_velocity_I=air_v,
        node_radius=tet.diameter_m / 2.0,
        target_kind=kind_id[tgt.kind],
        target_mass=tgt.mass_kg,
        target_inertia=t_inertia,
        normals=np.ascontiguousarray(normals, dtype=np.float64),
        offsets=np.ascontiguousarray(offsets, dtype=np.float64),
        vertices=np.ascontiguousarray(verts, dtype=np.float64),
        edges=edges,
        contact_tol=INSIDE_TOL_REL * max(brad, 1e-3),
        prm_node=ContactParams(
            K=con.node_stiffness,
            n=con.exponent,
            d_c=con.node_damping_n_s_m,
            mu_s=con.mu_static,
            mu_d=con.mu_dynamic,
            v_s=con.stribeck_speed_m_s,
            p=con.stribeck_exponent,
            k_t=con.tanh_gain_s_m,
        ),
        prm_module=ContactParams(
            K=con.module_stiffness,
            n=con.exponent,
            d_c=con.module_damping_n_s_m,
            mu_s=con.mu_static,
            mu_d=con.mu_dynamic,
            v_s=con.stribeck_speed_m_s,
            p=con.stribeck_exponent,
            k_t=con.tanh_gain_s_m,
        ),
        bounding_radius=brad,
        box_B=box_B,
        cparams=cparams,
        flags=flags,
        break_strain=tet.break_strain,
        method=METHOD_IDS[method],
        method_name=method,
        dt_s=dt_used,
        requested_dt_s=dt,
        substeps=substeps,
        horizon_s=horizon,
        limits=lim,
        left_out=left_out,
        models_on=models_on,
        capture={
            "wrap_margin_m": scene.capture.wrap_margin_m,
            "wrap_faces": float(scene.capture.wrap_faces),
            "hold_distance_m": hold,
        },
        guard_energy_growth=scene.integrator.guard_energy_growth,
    )

    # --- initial state
    ini = scene.initial
    rng = np.random.default_rng(scene.seed)
    hub = np.array(ini.hub_position_I_m, dtype=np.float64)
    v0 = np.array(ini.velocity_I_m_s, dtype=np.float64)
    spin = np.array([0.0, ini.spin_rad_s, 0.0])
    x = np.zeros((P, 3))
    x[0] = hub
    q = np.zeros((M, 4))
    total = (n_arm + 1) * seg_l0 * ini.extension + s / 2.0
    radial = np.zeros((P, 3))
    for a in range(arms):
        th = math.radians(ini.arm_angle0_deg + 360.0 * a / arms)
        e = np.array([math.cos(th), 0.0, math.sin(th)])
        first = 1 + a * n_arm
        for j in range(n_arm):
            x[first + j] = hub + e * (j + 1) * seg_l0 * ini.extension
            radial[first + j] = e * (j + 1) * seg_l0 * ini.extension / total
        x[N + a] = hub + e * total
        radial[N + a] = e
        q[a] = _rotation_to(e)
    v = v0 + ini.radial_speed_m_s * radial + np.cross(spin, x - hub)
    if ini.perturbation_m_s > 0.0:
        v += rng.normal(0.0, ini.perturbation_m_s, size=v.shape)
    hw = np.tile(mod.wheel_momentum_B_nms, (M, 1)).astype(np.float64)
    L = np.zeros((M, 3))
    for a in range(M):
        R = Rotation.from_quat(q[a]).as_matrix()
        w_B = R.T @ spin
        L[a] = R @ (inertia_mod[a] * w_B + hw[a])
    w_T = np.radians(np.array(tgt.omega_T_deg_s, dtype=np.float64))
    state = State(
        t_s=0.0,
        x=x,
        v=v,
        q=q,
        L=L,
        hw=hw,
        tr=np.zeros(3),
        tv=np.array(tgt.velocity_I_m_s, dtype=np.float64),
        tq=np.array([0.0, 0.0, 0.0, 1.0]),
        tL=t_inertia * w_T,
        n_e=np.zeros((N, 3)),
        in_c=np.zeros(N, dtype=np.int64),
        n_em=np.zeros((M, 8, 3)),
        in_cm=np.zeros((M, 8), dtype=np.int64),
        latch=np.zeros((M, 7)),
        # rows: nodes, module corners (8 M), module target-feature contacts
        ccache=np.zeros((N + 8 * M + M * feature_capacity(len(verts), len(edges)), 7)),
    )
    return model, state
