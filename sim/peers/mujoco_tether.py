"""The compiled tether as a MuJoCo model (``mujoco`` from the ``bench`` extra).

One body per point (121 nodes + 3 modules = 124 bodies), each on three slide joints
(x, y, z: a point mass, no rotation), joined parent → child by spatial tendons with the
segment's stiffness, damping and a dead-band spring length ``0 l0`` (zero force for
0 ≤ length ≤ l0: exactly a pull-only spring). A module's tendon ends at a site offset by
its attachment lever in the module's body frame; a module also has a ball joint and the
scene's inertia (it turns as ours does) and is a box of the scene's size. The target,
when present, is a free rigid body (the scene's mass and principal inertia, its pose and
velocity) with a box geom; only node/module–target contacts are enabled. Gravity off, semi-implicit
Euler (MuJoCo's default ``Euler``).

Contact (``matched=True``, the default): the node and module geoms carry ``solref`` /
``solimp`` fitted so that a static load gives the Hertz depth of the scene's K
(``sim.peers.contact_match``), ``priority`` 1 so the pair takes them, and friction μd
with ``condim`` 3. ``matched=False`` leaves MuJoCo's default soft contact (solref 0.02),
far softer than the scene.

Differences from our plant that remain: MuJoCo's tendon damping also acts while slack
(ours is pull-only in total), the modules' rotation is MuJoCo's Euler step of ω (ours
steps the angular momentum), contact is MuJoCo's soft
constraint model (Hertz-matched in statics) and pyramidal Coulomb friction rather than
Hertz + Anderson friction.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from sim.peers.contact_match import MatchedContact, match

# static load ranges (N) over which the MuJoCo contact is fitted to Hertz: a node from a
# light touch to a wrap over an edge under capture tension; a module from resting
# contact to the 15 m/s impact
NODE_LOADS_N = (0.1, 30.0)
MODULE_LOADS_N = (10.0, 2.0e4)


def matched_contacts(model: Any) -> tuple[MatchedContact, MatchedContact]:
    """(node, module) MuJoCo contact parameters matched to the model's Hertz contact."""
    c = model.contact
    kn, dn, km, dm, expo = (float(v) for v in (c.node_stiffness, c.node_damping,
                                               c.module_stiffness, c.module_damping,
                                               c.exponent))  # fmt: skip
    node_mass = float(np.median(model.mass[1 : model.n_nodes]))
    module_mass = float(model.mass[model.n_nodes])
    return (
        match(kn, dn, node_mass, NODE_LOADS_N, expo),
        match(km, dm, module_mass, MODULE_LOADS_N, expo),
    )


def _contact_attrs(c: MatchedContact | None, mu: float) -> str:
    if c is None:
        return ""
    imp = " ".join(f"{v:.12g}" for v in c.solimp)
    return (
        f' priority="1" solref="{c.solref[0]:.12g} {c.solref[1]:.12g}" solimp="{imp}"'
        f' friction="{mu:.9g} 0.005 0.0001" condim="3"'
    )


def _target_body(model: Any, state: Any, contact: bool) -> list[str]:
    """The target as a free body (dynamic in the scene) or a static geom, at its pose."""
    half = (model.vertices.max(axis=0) - model.vertices.min(axis=0)) / 2
    quat = state.tq[[3, 0, 1, 2]]  # MuJoCo quaternions are scalar first
    pose = (
        f'pos="{state.tr[0]:.12g} {state.tr[1]:.12g} {state.tr[2]:.12g}" '
        f'quat="{quat[0]:.12g} {quat[1]:.12g} {quat[2]:.12g} {quat[3]:.12g}"'
    )
    geom = (
        f'<geom name="target" type="box" size="{half[0]:.9g} {half[1]:.9g} {half[2]:.9g}" '
        f'contype="0" conaffinity="{1 if contact else 0}"'
    )
    if model.target_kind != 2:
        return [f"    {geom} {pose}/>"]
    inertia = " ".join(f"{v:.12g}" for v in model.target_inertia)
    return [
        f'    <body name="target" {pose}>',
        '      <freejoint name="target"/>',
        f'      <inertial pos="0 0 0" mass="{model.target_mass:.12g}" diaginertia="{inertia}"/>',
        f'      {geom} mass="0"/>',
        "    </body>",
    ]


def build_mjcf(
    model: Any, state: Any, dt: float, contact: bool = True, matched: bool = True
) -> str:
    """MJCF text of the tether of ``model`` at ``state`` (positions in the world frame)."""
    P, N = model.n_points, model.n_nodes
    lines = [
        '<mujoco model="bolas-tether">',
        f'  <option timestep="{dt:.10g}" gravity="0 0 0" integrator="Euler"/>',
        '  <size memory="256M"/>',
        "  <worldbody>",
    ]
    node_c = module_c = None
    if model.target_kind != 0 and matched and contact:
        node_c, module_c = matched_contacts(model)
    mu = float(model.contact.mu_dynamic)
    radius = model.node_radius
    half_box = np.abs(model.box_B).max(axis=0) if model.n_modules else np.zeros(3)
    ct = 1 if contact else 0
    for i in range(P):
        x = state.x[i]
        lines.append(f'    <body name="p{i}" pos="{x[0]:.12g} {x[1]:.12g} {x[2]:.12g}">')
        for axis, name in (("1 0 0", "x"), ("0 1 0", "y"), ("0 0 1", "z")):
            lines.append(f'      <joint name="j{i}{name}" type="slide" axis="{axis}"/>')
        site = np.zeros(3)
        if i < N:
            shape = f'type="sphere" size="{radius:.9g}"{_contact_attrs(node_c, mu)}'
            mass = f'mass="{model.mass[i]:.12g}"'
        else:  # slides in I above, then a child body in B (initial attitude) on a ball joint
            b = i - N
            qm = state.q[b][[3, 0, 1, 2]]
            eps = 1e-9 * model.mass[i]  # MuJoCo wants mass on every moving body
            lines.append(
                f'      <inertial pos="0 0 0" mass="{model.mass[i] - eps:.15g}" '
                'diaginertia="1e-12 1e-12 1e-12"/>'
            )
            lines.append(
                f'      <body name="r{i}" quat="{qm[0]:.12g} {qm[1]:.12g} {qm[2]:.12g} '
                f'{qm[3]:.12g}">'
            )
            lines.append(f'      <joint name="j{i}r" type="ball"/>')
            inertia = " ".join(f"{v:.12g}" for v in model.inertia_B[b])
            lines.append(f'      <inertial pos="0 0 0" mass="{eps:.12g}" diaginertia="{inertia}"/>')
            shape = (
                f'type="box" size="{half_box[0]:.9g} {half_box[1]:.9g} {half_box[2]:.9g}"'
                f"{_contact_attrs(module_c, mu)}"
            )
            mass = 'mass="0"'
            site = model.attach_B[b]
        lines.append(f'      <geom {shape} {mass} contype="{ct}" conaffinity="0"/>')
        lines.append(
            f'      <site name="s{i}" pos="{site[0]:.12g} {site[1]:.12g} {site[2]:.12g}"/>'
        )
        if i >= N:
            lines.append("      </body>")
        lines.append("    </body>")
    if model.target_kind != 0:  # after the points: its free joint's DOFs come last
        lines += _target_body(model, state, contact)
    lines.append("  </worldbody>")
    lines.append("  <tendon>")
    for i in range(1, P):
        p = int(model.parent[i])
        lines.append(
            f'    <spatial stiffness="{model.k[i]:.12g}" damping="{model.d[i]:.12g}" '
            f'springlength="0 {model.l0[i]:.12g}">'
        )
        lines.append(f'      <site site="s{p}"/>')
        lines.append(f'      <site site="s{i}"/>')
        lines.append("    </spatial>")
    lines.append("  </tendon>")
    lines.append("</mujoco>")
    return "\n".join(lines)


def build(
    model: Any, state: Any, dt: float, contact: bool = True, matched: bool = True
) -> tuple[Any, Any]:
    """(MjModel, MjData) with the state's positions and velocities (a free target last:
    its linear velocity and its body-frame angular velocity)."""
    import mujoco

    m = mujoco.MjModel.from_xml_string(build_mjcf(model, state, dt, contact, matched))
    d = mujoco.MjData(m)
    N = model.n_nodes
    for i in range(model.n_points):
        for a, name in enumerate("xyz"):
            d.qvel[m.jnt_dofadr[m.joint(f"j{i}{name}").id]] = state.v[i, a]
        if i >= N:  # ball joint: body-frame angular velocity (wheels at rest)
            b = i - N
            R = Rotation.from_quat(state.q[b])
            w_B = (R.inv().apply(state.L[b]) - state.hw[b]) / model.inertia_B[b]
            adr = m.jnt_dofadr[m.joint(f"j{i}r").id]
            d.qvel[adr : adr + 3] = w_B
    if model.target_kind == 2:
        R = Rotation.from_quat(state.tq)
        adr = m.jnt_dofadr[m.joint("target").id]
        d.qvel[adr : adr + 3] = state.tv
        d.qvel[adr + 3 : adr + 6] = R.inv().apply(state.tL) / model.target_inertia
    mujoco.mj_forward(m, d)
    return m, d


def positions(m: Any, d: Any, n_points: int) -> np.ndarray:
    """World positions (P, 3) of the points (the bodies' origins) at ``d.qpos`` (after
    ``mj_step`` ``d.xpos`` still holds the kinematics of the step's start: recomputed)."""
    import mujoco

    mujoco.mj_kinematics(m, d)
    return np.array([d.xpos[m.body(f"p{i}").id] for i in range(n_points)])


def warnings(d: Any) -> dict[str, int]:
    """MuJoCo's warning counters (a NaN/instability resets the state and counts here)."""
    import mujoco

    out = {}
    for name in dir(mujoco.mjtWarning):
        if name.startswith("mjWARN_"):
            out[name] = int(d.warning[int(getattr(mujoco.mjtWarning, name))].number)
    return out
