"""Numpy reference implementations of the tether forces (tests compare the kernels to these).

Vectorised over segments; slow only by a constant. Same conventions as
``sim.physics.kernels``: segment i joins ``parent[i]`` to point i (or to module i's
attachment point ``x_i + R(q) a_B``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

Array = NDArray[np.float64]


def segment_ends(
    x: Array,
    v: Array,
    q: Array,
    L: Array,
    hw: Array,
    inertia_B: Array,
    attach_B: Array,
    n_nodes: int,
) -> tuple[Array, Array, Array]:
    """Child-end positions and velocities of every point (modules: the attachment point)
    and the lever arms a_I (M, 3)."""
    end, vend = x.copy(), v.copy()
    a_I = np.zeros((0, 3))
    if q.shape[0]:
        R = Rotation.from_quat(q)
        a_I = R.apply(attach_B)
        w_B = (R.inv().apply(L) - hw) / inertia_B
        w_I = R.apply(w_B)
        end[n_nodes:] += a_I
        vend[n_nodes:] += np.cross(w_I, a_I)
    return end, vend, a_I


def tether_forces(
    x: Array,
    v: Array,
    parent: NDArray[np.int64],
    l0: Array,
    k: Array,
    d: Array,
    *,
    q: Array | None = None,
    L: Array | None = None,
    hw: Array | None = None,
    inertia_B: Array | None = None,
    attach_B: Array | None = None,
) -> tuple[Array, Array]:
    """Pull-only Kelvin–Voigt forces (P, 3) and module torques (M, 3), SPEC.md §3.1:

    T = max(0, k (|r| − l0) + d (v_rel · r̂)) when |r| > l0, else 0; the child end gets
    −T r̂, the parent +T r̂ (r from parent to child end).
    """
    P = x.shape[0]
    M = 0 if q is None else q.shape[0]
    if M:
        assert q is not None and L is not None and hw is not None
        assert inertia_B is not None and attach_B is not None
        end, vend, a_I = segment_ends(x, v, q, L, hw, inertia_B, attach_B, P - M)
    else:
        end, vend, a_I = x, v, np.zeros((0, 3))
    i = np.arange(1, P)
    p = parent[1:]
    r = end[i] - x[p]
    ln = np.linalg.norm(r, axis=1)
    rhat = r / ln[:, None]
    rate = np.einsum("ij,ij->i", vend[i] - v[p], rhat)
    T = k[1:] * (ln - l0[1:]) + d[1:] * rate
    T = np.where(ln > l0[1:], np.maximum(T, 0.0), 0.0)
    f = T[:, None] * rhat
    F = np.zeros((P, 3))
    np.add.at(F, p, f)
    np.add.at(F, i, -f)
    tau = np.zeros((M, 3))
    if M:
        tau = np.cross(a_I, -f[P - M - 1 :])
    return F, tau


def drag_forces(
    x: Array, v: Array, parent: NDArray[np.int64], n_nodes: int, rho: float, diameter: float,
    cd: float, air_v: Array,
) -> Array:  # fmt: skip
    """Aerodynamic drag on tether nodes (SPEC.md §3.4, Aslanov & Ledkov):

        F_i = (ρ |w_i| d c_d / 4) Σ_s n_s / |r_s|,   n_s = (w_i × r_s) × r_s = −|r_s|² w_⊥,

    summed over the segments s adjacent to node i (each half-segment moves rigidly with
    its node), w_i = v_i − v_air the velocity relative to the air, r_s the segment vector
    (either orientation: n is quadratic in r). Points ≥ n_nodes (modules) carry no tether
    drag. (Module segments use the module centre here; the kernels use the attachment
    point — tests use module-free configurations.)
    """
    P = x.shape[0]
    F = np.zeros((P, 3))
    w = v - air_v
    sp = np.linalg.norm(w, axis=1)
    for i in range(1, P):
        p = int(parent[i])
        r = x[i] - x[p]
        ln = np.linalg.norm(r)
        for j in (p, i):
            if j >= n_nodes:
                continue
            n = np.cross(np.cross(w[j], r), r)
            F[j] += rho * sp[j] * diameter * cd / 4.0 * n / ln
    return F
