"""numpy oracles of the contact laws (SPEC §3.2 Hertz, §3.3 Anderson), for tests only:
the simulator has one compiled definition of each (``sim.physics.contact.forces``)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim.physics.contact.params import ContactParams


def hertz_normal_force(
    delta_m: ArrayLike, delta_dot_m_s: ArrayLike, params: ContactParams
) -> NDArray[np.float64]:
    """Normal force magnitudes (N), ``max(0, K delta^n + d_c delta_dot)`` where delta > 0."""
    d = np.asarray(delta_m, dtype=np.float64)
    dd = np.broadcast_to(np.asarray(delta_dot_m_s, dtype=np.float64), d.shape)
    pos = np.maximum(d, 0.0)
    f = params.K * pos**params.n + params.d_c * dd
    return np.where(d > 0.0, np.maximum(f, 0.0), 0.0)


def friction_force(
    f_normal_n: ArrayLike, v_slip_m_s: ArrayLike, params: ContactParams
) -> NDArray[np.float64]:
    """Explicit Anderson friction force vectors (K, 3), N, opposing the slip velocity (K, 3).

    The reference form of SPEC §3.3; stepping should use the implicit update instead.
    """
    fn = np.asarray(f_normal_n, dtype=np.float64)
    v = np.asarray(v_slip_m_s, dtype=np.float64)
    speed = np.linalg.norm(v, axis=-1)
    mu = params.mu_d + (params.mu_s - params.mu_d) * np.exp(-((speed / params.v_s) ** params.p))
    mag = fn * mu * np.tanh(params.k_t * speed)
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.where(speed[..., None] > 0.0, v / speed[..., None], 0.0)
    return -mag[..., None] * unit
