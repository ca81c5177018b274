"""Reaction wrench on the target from contact forces on nodes or bodies.

Newton's third law in its strong form: the target receives ``-f`` along the same line of
action. For point-mass tether nodes the force acts at the node centre (a point mass takes no
torque), so the lever arm is node centre − target CoM; with that choice total linear and
angular momentum are conserved exactly by each contact impulse. For rigid modules pass the
contact witness point and give the module the torque of ``+f`` about its own CoM.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray


@njit(cache=True)
def reaction_wrench_kernel(forces, points, com, out_force, out_torque):
    """Sum of ``-forces[k]`` (N) and of ``(points[k] - com) × (-forces[k])`` (N·m)."""
    fx = fy = fz = 0.0
    tx = ty = tz = 0.0
    for k in range(forces.shape[0]):
        ax, ay, az = -forces[k, 0], -forces[k, 1], -forces[k, 2]
        rx, ry, rz = points[k, 0] - com[0], points[k, 1] - com[1], points[k, 2] - com[2]
        fx += ax
        fy += ay
        fz += az
        tx += ry * az - rz * ay
        ty += rz * ax - rx * az
        tz += rx * ay - ry * ax
    out_force[0], out_force[1], out_force[2] = fx, fy, fz
    out_torque[0], out_torque[1], out_torque[2] = tx, ty, tz


def reaction_wrench(
    forces_on_nodes: ArrayLike, points: ArrayLike, com: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Force (3,) N and torque about ``com`` (3,) N·m on the target, all in one frame.

    forces_on_nodes (K, 3) N: contact forces acting ON the nodes/bodies; points (K, 3) m:
    their points of application; com (3,) m: the target's centre of mass.
    """
    f = np.ascontiguousarray(forces_on_nodes, dtype=np.float64).reshape(-1, 3)
    p = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    c = np.ascontiguousarray(com, dtype=np.float64)
    if p.shape != f.shape:
        raise ValueError(f"points: expected shape {f.shape} like forces_on_nodes, got {p.shape}")
    if c.shape != (3,):
        raise ValueError(f"com: expected shape (3,), got {c.shape}")
    out_f, out_t = np.empty(3), np.empty(3)
    reaction_wrench_kernel(f, p, c, out_f, out_t)
    return out_f, out_t
