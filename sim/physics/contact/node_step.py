"""One fused, compiled contact pass for all tether nodes against a (moving) target.

``node_contact_step_kernel`` does, per node, in one loop and without allocation: frame change
I → T, broad phase, exact signed distance with persistence (``persistence``), Hertz elastic
force, the backward-Euler damping + friction update (``forces``) in the target-surface frame,
and the accumulation of the reaction wrench on the target. It is the composition of the
public pieces (tested equal to it) for a stepper that is itself compiled.

Frames: ``R_IT`` rotates T vectors into I; ``p_IT`` is the origin of T in I; the target
moves with velocity ``V_I`` of the point ``com_I`` and angular velocity ``w_I`` (both in I), so
the surface velocity at a node is ``V_I + w_I × (r_I - com_I)``. For a kinematic target, pass
its prescribed motion and ignore the returned wrench.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from sim.physics.contact.forces import implicit_contact_one
from sim.physics.contact.params import ContactParams, validate_contact_params
from sim.physics.contact.persistence import ContactState, sphere_contact_one
from sim.physics.contact.polyhedron import Polyhedron
from sim.physics.contact.queries import INSIDE_TOL_REL


@njit(cache=True)
def node_contact_step_kernel(
    r_I, v_pred_I, v_prev_I, mass, radius, dt, prm,
    p_IT, R_IT, com_I, V_I, w_I,
    sphere_center, sphere_radius, aabb_min, aabb_max, verts, normals, offsets, edges, tol,
    active, face, out_v, out_f, out_wrench,
):  # fmt: skip
    """Contact pass for N nodes. See the module docstring.

    r_I, v_pred_I, v_prev_I: (N, 3) positions, velocities predicted with all non-contact
    forces, velocities at the step start (I frame); mass (N,) kg; radius m; dt s.
    Writes out_v (N, 3) (= v_pred for nodes not in contact), out_f (N, 3) contact force on
    each node (N, zero if none), out_wrench (6,) force and torque about com_I on the target
    (I frame). Updates ``active``/``face``. Returns (number of contacts, max depth m).
    """
    for j in range(6):
        out_wrench[j] = 0.0
    count = 0
    max_depth = 0.0
    rr = (sphere_radius + radius) ** 2
    for i in range(r_I.shape[0]):
        dx, dy, dz = r_I[i, 0] - p_IT[0], r_I[i, 1] - p_IT[1], r_I[i, 2] - p_IT[2]
        px = R_IT[0, 0] * dx + R_IT[1, 0] * dy + R_IT[2, 0] * dz
        py = R_IT[0, 1] * dx + R_IT[1, 1] * dy + R_IT[2, 1] * dz
        pz = R_IT[0, 2] * dx + R_IT[1, 2] * dy + R_IT[2, 2] * dz
        hit = False
        sd = nx = ny = nz = 0.0
        ex, ey, ez = px - sphere_center[0], py - sphere_center[1], pz - sphere_center[2]
        far = ex * ex + ey * ey + ez * ez > rr
        far = far or px < aabb_min[0] - radius or px > aabb_max[0] + radius
        far = far or py < aabb_min[1] - radius or py > aabb_max[1] + radius
        far = far or pz < aabb_min[2] - radius or pz > aabb_max[2] + radius
        if far:
            active[i] = False
            face[i] = -1
        else:
            hit, sd, nx, ny, nz, _, _, _ = sphere_contact_one(
                i, px, py, pz, radius, verts, normals, offsets, edges, tol, active, face
            )
        if not hit:
            for j in range(3):
                out_v[i, j] = v_pred_I[i, j]
                out_f[i, j] = 0.0
            continue
        count += 1
        depth = -sd
        max_depth = max(max_depth, depth)
        # normal in I
        mx = R_IT[0, 0] * nx + R_IT[0, 1] * ny + R_IT[0, 2] * nz
        my = R_IT[1, 0] * nx + R_IT[1, 1] * ny + R_IT[1, 2] * nz
        mz = R_IT[2, 0] * nx + R_IT[2, 1] * ny + R_IT[2, 2] * nz
        ax, ay, az = r_I[i, 0] - com_I[0], r_I[i, 1] - com_I[1], r_I[i, 2] - com_I[2]
        sx = V_I[0] + w_I[1] * az - w_I[2] * ay
        sy = V_I[1] + w_I[2] * ax - w_I[0] * az
        sz = V_I[2] + w_I[0] * ay - w_I[1] * ax
        f_el = prm.K * depth**prm.n
        ux, uy, uz, _ = implicit_contact_one(
            v_pred_I[i, 0] - sx, v_pred_I[i, 1] - sy, v_pred_I[i, 2] - sz,
            v_prev_I[i, 0] - sx, v_prev_I[i, 1] - sy, v_prev_I[i, 2] - sz,
            mx, my, mz, f_el, dt, mass[i], prm,
        )  # fmt: skip
        out_v[i, 0], out_v[i, 1], out_v[i, 2] = ux + sx, uy + sy, uz + sz
        k = mass[i] / dt
        fx = (out_v[i, 0] - v_pred_I[i, 0]) * k
        fy = (out_v[i, 1] - v_pred_I[i, 1]) * k
        fz = (out_v[i, 2] - v_pred_I[i, 2]) * k
        out_f[i, 0], out_f[i, 1], out_f[i, 2] = fx, fy, fz
        out_wrench[0] -= fx
        out_wrench[1] -= fy
        out_wrench[2] -= fz
        out_wrench[3] -= ay * fz - az * fy
        out_wrench[4] -= az * fx - ax * fz
        out_wrench[5] -= ax * fy - ay * fx
    return count, max_depth


class NodeContactResult(NamedTuple):
    """Result of ``node_contact_step``: new velocities (N, 3) m/s, contact forces on the
    nodes (N, 3) N, force (3,) N and torque (3,) N·m on the target about com_I, number of
    contacts, deepest penetration (m)."""

    v_new: NDArray[np.float64]
    f_nodes: NDArray[np.float64]
    force_target: NDArray[np.float64]
    torque_target: NDArray[np.float64]
    n_contacts: int
    max_depth_m: float


def node_contact_step(
    state: ContactState,
    poly: Polyhedron,
    params: ContactParams,
    r_I: ArrayLike,
    v_pred_I: ArrayLike,
    v_prev_I: ArrayLike,
    mass: ArrayLike,
    radius_m: float,
    dt: float,
    p_IT: ArrayLike,
    R_IT: ArrayLike,
    com_I: ArrayLike | None = None,
    V_I: ArrayLike | None = None,
    w_I: ArrayLike | None = None,
) -> NodeContactResult:
    """Python entry to ``node_contact_step_kernel`` (defaults: com at p_IT, target at rest)."""
    prm = validate_contact_params(params)
    r = np.ascontiguousarray(r_I, dtype=np.float64)
    n = r.shape[0]
    if r.ndim != 2 or r.shape[1] != 3:
        raise ValueError(f"r_I: expected shape (N, 3), got {r.shape}")
    vp = np.ascontiguousarray(v_pred_I, dtype=np.float64).reshape(n, 3)
    vq = np.ascontiguousarray(v_prev_I, dtype=np.float64).reshape(n, 3)
    m = np.ascontiguousarray(np.broadcast_to(mass, (n,)), dtype=np.float64)
    if np.any(~(m > 0)):
        raise ValueError("mass: expected masses > 0 kg")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt: expected a finite step > 0 s, got {dt!r}")
    p = np.ascontiguousarray(p_IT, dtype=np.float64).reshape(3)
    R = np.ascontiguousarray(R_IT, dtype=np.float64).reshape(3, 3)
    com = p.copy() if com_I is None else np.ascontiguousarray(com_I, dtype=np.float64).reshape(3)
    V = np.zeros(3) if V_I is None else np.ascontiguousarray(V_I, dtype=np.float64).reshape(3)
    w = np.zeros(3) if w_I is None else np.ascontiguousarray(w_I, dtype=np.float64).reshape(3)
    out_v, out_f, wrench = np.empty((n, 3)), np.empty((n, 3)), np.empty(6)
    k, depth = node_contact_step_kernel(
        r, vp, vq, m, float(radius_m), float(dt), prm, p, R, com, V, w,
        poly.sphere_center, poly.sphere_radius, poly.aabb_min, poly.aabb_max, poly.vertices,
        poly.normals, poly.offsets, poly.edges, INSIDE_TOL_REL * poly.scale,
        state.active, state.face, out_v, out_f, wrench,
    )  # fmt: skip
    return NodeContactResult(out_v, out_f, wrench[:3].copy(), wrench[3:].copy(), int(k), depth)
