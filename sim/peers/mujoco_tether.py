"""The compiled tether as a MuJoCo model (``mujoco`` from the ``bench`` extra).

One body per point (121 nodes + 3 modules = 124 bodies), each on three slide joints
(x, y, z: a point mass, no rotation), joined parent → child by spatial tendons with the
segment's stiffness, damping and a dead-band spring length ``0 l0`` (zero force for
0 ≤ length ≤ l0: exactly a pull-only spring). A module's tendon ends at a site offset by
its attachment lever in the module's initial attitude (the modules do not rotate here).
The target, when present, is a static box geom; only node/module–target contacts are
enabled. Gravity off, semi-implicit Euler (MuJoCo's default ``Euler``).

Differences from our plant that remain: MuJoCo's tendon damping also acts while slack
(ours is pull-only in total), modules have no attitude, contact is MuJoCo's soft
constraint model rather than Hertz + Anderson friction.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation


def build_mjcf(model: Any, state: Any, dt: float, contact: bool = True) -> str:
    """MJCF text of the tether of ``model`` at ``state`` (positions in the world frame)."""
    P, N = model.n_points, model.n_nodes
    lines = [
        '<mujoco model="bolas-tether">',
        f'  <option timestep="{dt:.10g}" gravity="0 0 0" integrator="Euler"/>',
        '  <size memory="64M"/>',
        "  <worldbody>",
    ]
    if model.target_kind != 0:
        half = (model.vertices.max(axis=0) - model.vertices.min(axis=0)) / 2
        quat = state.tq[[3, 0, 1, 2]]  # MuJoCo quaternions are scalar first
        lines.append(
            f'    <geom name="target" type="box" size="{half[0]:.9g} {half[1]:.9g} {half[2]:.9g}" '
            f'pos="{state.tr[0]:.9g} {state.tr[1]:.9g} {state.tr[2]:.9g}" '
            f'quat="{quat[0]:.9g} {quat[1]:.9g} {quat[2]:.9g} {quat[3]:.9g}" '
            f'contype="0" conaffinity="{1 if contact else 0}"/>'
        )
    radius = model.node_radius
    for i in range(P):
        x = state.x[i]
        ct = 1 if contact else 0
        lines.append(f'    <body name="p{i}" pos="{x[0]:.12g} {x[1]:.12g} {x[2]:.12g}">')
        for axis, name in (("1 0 0", "x"), ("0 1 0", "y"), ("0 0 1", "z")):
            lines.append(f'      <joint name="j{i}{name}" type="slide" axis="{axis}"/>')
        size = radius if i < N else 0.05
        lines.append(
            f'      <geom type="sphere" size="{size:.9g}" mass="{model.mass[i]:.12g}" '
            f'contype="{ct}" conaffinity="0"/>'
        )
        site = np.zeros(3)
        if i >= N:
            site = Rotation.from_quat(state.q[i - N]).apply(model.attach_B[i - N])
        lines.append(
            f'      <site name="s{i}" pos="{site[0]:.12g} {site[1]:.12g} {site[2]:.12g}"/>'
        )
        lines.append("    </body>")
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


def build(model: Any, state: Any, dt: float, contact: bool = True) -> tuple[Any, Any]:
    """(MjModel, MjData) with the state's positions and velocities."""
    import mujoco

    m = mujoco.MjModel.from_xml_string(build_mjcf(model, state, dt, contact))
    d = mujoco.MjData(m)
    d.qvel[:] = state.v.reshape(-1)
    mujoco.mj_forward(m, d)
    return m, d


def positions(d: Any, n_points: int, x0: np.ndarray) -> np.ndarray:
    """World positions (P, 3) of the points: initial body position + slide displacement."""
    return x0 + d.qpos.reshape(n_points, 3)


def warnings(d: Any) -> dict[str, int]:
    """MuJoCo's warning counters (a NaN/instability resets the state and counts here)."""
    import mujoco

    out = {}
    for name in dir(mujoco.mjtWarning):
        if name.startswith("mjWARN_"):
            out[name] = int(d.warning[int(getattr(mujoco.mjtWarning, name))].number)
    return out
