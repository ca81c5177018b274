"""Quaternion helpers for the apps: Hamilton, scalar last ``(x, y, z, w)`` like scipy.

``q_AB`` rotates vectors of frame ``B`` into frame ``A``: ``v_A = rotate(q_AB, v_B)``;
``mul(q_AB, q_BC) = q_AC``. Plain numpy on (4,) / (3,) arrays (flight code: no scipy).
"""

from __future__ import annotations

import math

import numpy as np

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


def mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p ⊗ q`` (both scalar last)."""
    px, py, pz, pw = p
    qx, qy, qz, qw = q
    return np.array(
        [
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
            pw * qw - px * qx - py * qy - pz * qz,
        ]
    )


def conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (the inverse of a unit quaternion)."""
    return np.array([-q[0], -q[1], -q[2], q[3]])


def normalize(q: np.ndarray) -> np.ndarray:
    """``q / |q|`` with the scalar part made non-negative (one of the two equal signs)."""
    n = math.sqrt(float(q @ q))
    if not n > 0.0:
        raise ValueError(f"quaternion {q!r} has zero or non-finite norm")
    return q / n if q[3] >= 0.0 else -q / n


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a × b`` of two (3,) vectors (a few times faster than ``np.cross`` for one pair)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``v`` rotated by unit ``q`` (``R(q) v``)."""
    x, y, z, w = q
    v0, v1, v2 = v
    t0, t1, t2 = 2.0 * (y * v2 - z * v1), 2.0 * (z * v0 - x * v2), 2.0 * (x * v1 - y * v0)
    return np.array(
        [
            v0 + w * t0 + y * t2 - z * t1,
            v1 + w * t1 + z * t0 - x * t2,
            v2 + w * t2 + x * t1 - y * t0,
        ]
    )


def from_rotvec(phi: np.ndarray) -> np.ndarray:
    """Quaternion of the rotation vector ``phi`` (axis × angle, rad)."""
    angle = math.sqrt(float(phi @ phi))
    if angle < 1e-12:
        return normalize(np.array([0.5 * phi[0], 0.5 * phi[1], 0.5 * phi[2], 1.0]))
    s = math.sin(0.5 * angle) / angle
    return np.array([phi[0] * s, phi[1] * s, phi[2] * s, math.cos(0.5 * angle)])


def error_angle(q_a: np.ndarray, q_b: np.ndarray) -> float:
    """Angle of the rotation between ``q_a`` and ``q_b``, rad (0..π)."""
    d = abs(float(q_a @ q_b))
    return 2.0 * math.acos(min(1.0, d))


def matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of unit quaternion ``q`` (scalar last)."""
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
