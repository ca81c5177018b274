"""Persistent sphere contacts: a contact keeps the face it entered through (SPEC §3.2).

The nearest face of a point deep inside a polytope changes as the point moves; a Hertz force
along that nearest-face normal would flip direction past the body's medial surface and push a
node out through the far side. Rule, per node:

* centre outside the polytope (shallow contact, depth < radius): the exact closest-point
  result is unique and continuous — it is used as is, and the stored face follows the node
  (the face its centre is furthest outside of). A node sliding over an edge from one face to
  the next is therefore handled correctly.
* centre inside: the contact keeps the face stored when the centre crossed the surface (the
  face it entered through), with depth ``d_f - n_f·p + radius`` along ``n_f``; if the contact
  starts with the centre already inside (first detection deep), the nearest face is taken.
* separated (signed distance >= 0) or culled by the broad phase: the contact is released.

State: ``active (N,) bool`` and ``face (N,) int64`` (-1 when released), owned by the caller's
simulation state and updated in place.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from sim.physics.contact.polyhedron import Polyhedron
from sim.physics.contact.queries import INSIDE_TOL_REL, _as_points, point_polytope_kernel


class ContactState(NamedTuple):
    """Per-node contact memory: ``active (N,) bool``, ``face (N,) int64`` (-1 = none)."""

    active: NDArray[np.bool_]
    face: NDArray[np.int64]


class SphereContacts(NamedTuple):
    """The nodes in contact after an update (K of them), all in the target frame T.

    nodes (K,) node indices; signed_distance (K,) m (< 0; depth = -signed_distance);
    normal (K, 3) unit, target → node; point (K, 3) the contact point on the target surface
    (or on the entry-face plane for a deep contact).
    """

    nodes: NDArray[np.int64]
    signed_distance: NDArray[np.float64]
    normal: NDArray[np.float64]
    point: NDArray[np.float64]


def new_contact_state(n_nodes: int) -> ContactState:
    """All contacts released."""
    return ContactState(np.zeros(n_nodes, dtype=np.bool_), np.full(n_nodes, -1, dtype=np.int64))


@njit(cache=True, inline="always")
def sphere_contact_one(
    i, px, py, pz, radius, verts, normals, offsets, edges, tol, active, face,
):  # fmt: skip
    """Narrow phase + persistence for node i (centre p in T) that passed the broad phase.

    Updates active[i], face[i]; returns (in_contact, sd, nx, ny, nz, cx, cy, cz).
    """
    sd, nx, ny, nz, cx, cy, cz, fmax = point_polytope_kernel(
        px, py, pz, verts, normals, offsets, edges, tol
    )
    if sd - radius >= 0.0:
        active[i] = False
        face[i] = -1
        return False, sd - radius, nx, ny, nz, cx, cy, cz
    if sd <= 0.0:  # centre inside: keep the entry face
        f = face[i] if (active[i] and face[i] >= 0) else fmax
        nx, ny, nz = normals[f, 0], normals[f, 1], normals[f, 2]
        depth = offsets[f] - (nx * px + ny * py + nz * pz)
        sd = -depth
        cx, cy, cz = px + depth * nx, py + depth * ny, pz + depth * nz
        face[i] = f
    else:
        face[i] = fmax
    active[i] = True
    return True, sd - radius, nx, ny, nz, cx, cy, cz


@njit(cache=True)
def update_sphere_contacts_kernel(
    centers, radius, sphere_center, sphere_radius, aabb_min, aabb_max,
    verts, normals, offsets, edges, tol, active, face, out_idx, out_sd, out_n, out_c,
):  # fmt: skip
    """Broad phase + exact narrow phase + persistence for N spheres (see module docstring).

    Updates ``active``/``face`` in place; writes the K contacts to the first K rows of the
    out arrays (each sized N) and returns K.
    """
    count = 0
    rr = (sphere_radius + radius) ** 2
    for i in range(centers.shape[0]):
        px, py, pz = centers[i, 0], centers[i, 1], centers[i, 2]
        dx, dy, dz = px - sphere_center[0], py - sphere_center[1], pz - sphere_center[2]
        far = dx * dx + dy * dy + dz * dz > rr
        if not far:
            for j in range(3):
                if centers[i, j] < aabb_min[j] - radius or centers[i, j] > aabb_max[j] + radius:
                    far = True
                    break
        if far:
            active[i] = False
            face[i] = -1
            continue
        hit, sd, nx, ny, nz, cx, cy, cz = sphere_contact_one(
            i, px, py, pz, radius, verts, normals, offsets, edges, tol, active, face
        )
        if not hit:
            continue
        out_idx[count] = i
        out_sd[count] = sd
        out_n[count, 0], out_n[count, 1], out_n[count, 2] = nx, ny, nz
        out_c[count, 0], out_c[count, 1], out_c[count, 2] = cx, cy, cz
        count += 1
    return count


def update_sphere_contacts(
    state: ContactState, centers_T: ArrayLike, radius_m: float, poly: Polyhedron
) -> SphereContacts:
    """Find the spheres in contact and update ``state`` in place (module docstring)."""
    c = _as_points(centers_T, "centers_T")
    n = c.shape[0]
    if state.active.shape != (n,) or state.face.shape != (n,):
        raise ValueError(
            f"state: expected active and face of shape ({n},), got "
            f"{state.active.shape} and {state.face.shape}"
        )
    r = float(radius_m)
    if not np.isfinite(r) or r < 0.0:
        raise ValueError(f"radius_m: expected a finite length >= 0 in m, got {radius_m!r}")
    idx, sd, nrm, cp = np.empty(n, np.int64), np.empty(n), np.empty((n, 3)), np.empty((n, 3))
    k = update_sphere_contacts_kernel(
        c,
        r,
        poly.sphere_center,
        poly.sphere_radius,
        poly.aabb_min,
        poly.aabb_max,
        poly.vertices,
        poly.normals,
        poly.offsets,
        poly.edges,
        INSIDE_TOL_REL * poly.scale,
        state.active,
        state.face,
        idx,
        sd,
        nrm,
        cp,
    )
    return SphereContacts(idx[:k].copy(), sd[:k].copy(), nrm[:k].copy(), cp[:k].copy())
