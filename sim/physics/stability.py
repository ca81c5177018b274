"""Step limits computed from the compiled model, per integrator (see ``sim.physics.steppers``).

* Highest tether mode: ω_max² = largest eigenvalue of M^-1/2 K M^-1/2 for the axial
  stiffness of the taut tree (exact dense eigenproblem up to 800 points; above that the
  Gershgorin bound, which for a uniform chain is the familiar ω_max ≈ 2 √(k/m_min));
  its modal damping ratio ζ = vᵀ M^-1/2 C M^-1/2 v / (2 ω) from the same eigenvector.
* Symplectic Euler on ẍ = −ω² x − 2ζω ẋ is stable iff h ≤ 2(√(1+ζ²) − ζ)/ω (Jury test of
  its 2 × 2 amplification matrix). RK4: the largest h with |R(hλ)| ≤ 1, λ = ω(−ζ ± i√(1−ζ²)).
* Contact (Hertz) is explicit in every method: its stiffness at the scene's penetration
  bound, n K δ_b^(n−1), over the node mass / the module corner's effective mass.
  RK4 also has contact damping d_c/m and friction (f_N μs kt / m) explicit.
* Module rotation is explicit in every method: the last segment's stiffness on the
  attachment lever, k |a|² / I_min.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from sim.physics.model import ContactConstants, ForceModels

DENSE_LIMIT = 800


def _rk4_amp(z: complex) -> float:
    return abs(1 + z + z * z / 2 + z**3 / 6 + z**4 / 24)


def rk4_limit(omega: float, zeta: float) -> float:
    """Largest h (s) with the RK4 amplification ≤ 1 at λ = ω(−ζ ± i√(1−ζ²)) (ζ ≥ 1: real)."""
    if omega <= 0.0:
        return math.inf
    if zeta >= 1.0:
        lam = complex(-omega * (zeta + math.sqrt(zeta * zeta - 1.0)), 0.0)
    else:
        lam = omega * complex(-zeta, math.sqrt(1.0 - zeta * zeta))
    lo, hi = 0.0, 10.0 / omega
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if _rk4_amp(mid * lam) <= 1.0 + 1e-12:
            lo = mid
        else:
            hi = mid
    return lo


def symplectic_euler_limit(omega: float, zeta: float) -> float:
    """2(√(1+ζ²) − ζ)/ω, s."""
    if omega <= 0.0:
        return math.inf
    return 2.0 * (math.sqrt(1.0 + zeta * zeta) - zeta) / omega


def tether_mode(
    mass: NDArray[np.float64],
    parent: NDArray[np.int64],
    k: NDArray[np.float64],
    d: NDArray[np.float64],
) -> tuple[float, float]:
    """(ω_max rad/s, ζ of that mode) of the taut tree with axial springs k and dampers d."""
    P = mass.shape[0]
    if P < 2 or not np.any(k[1:] > 0):
        return 0.0, 0.0
    sq = 1.0 / np.sqrt(mass)
    if P <= DENSE_LIMIT:
        Kmat = np.zeros((P, P))
        Cmat = np.zeros((P, P))
        for i in range(1, P):
            p = int(parent[i])
            for mat, val in ((Kmat, k[i]), (Cmat, d[i])):
                mat[i, i] += val
                mat[p, p] += val
                mat[i, p] -= val
                mat[p, i] -= val
        Ks = sq[:, None] * Kmat * sq[None, :]
        w2, vecs = np.linalg.eigh(Ks)
        vec = vecs[:, -1]
        omega = math.sqrt(max(w2[-1], 0.0))
        c = float(vec @ (sq[:, None] * Cmat * sq[None, :]) @ vec)
        return omega, c / (2.0 * omega) if omega > 0 else 0.0
    # Gershgorin bound on M^-1/2 K M^-1/2 (rows: Σ k/m_i + Σ k/√(m_i m_j))
    row = np.zeros(P)
    for i in range(1, P):
        p = int(parent[i])
        row[i] += k[i] / mass[i] + k[i] * sq[i] * sq[p]
        row[p] += k[i] / mass[p] + k[i] * sq[i] * sq[p]
    omega = math.sqrt(row.max())
    ratio = float(np.max(d[1:] / np.maximum(k[1:], 1e-300)))
    return omega, ratio * omega / 2.0


class ExplicitTerms(NamedTuple):
    """The masses, levers and stiffness of the terms every method treats explicitly."""

    node_mass_min: float  # kg
    module_corner_mass: float  # effective mass of a module corner, worst direction, kg
    module_lever_m: float  # attachment lever, m
    module_inertia_min: float  # kg m²
    last_segment_k: float  # stiffness of a module's own segment, N/m


def limits(
    mass: NDArray[np.float64],
    parent: NDArray[np.int64],
    k: NDArray[np.float64],
    d: NDArray[np.float64],
    terms: ExplicitTerms,
    cc: ContactConstants,
    fm: ForceModels,
    limiting: dict[str, str],
) -> dict[str, float]:
    """Step limits (s) for each method and the figures they come from; ``limiting`` is
    filled with the name of the term that sets each method's limit."""
    omega, zeta = tether_mode(mass, parent, k, d)
    out: dict[str, float] = {"tether_omega_max_rad_s": omega, "tether_mode_zeta": zeta}
    expl = []  # (omega, zeta) pairs every method treats explicitly
    names: list[str] = []
    if terms.module_lever_m > 0.0 and terms.module_inertia_min > 0.0:
        w_rot = math.sqrt(terms.last_segment_k * terms.module_lever_m**2 / terms.module_inertia_min)
        out["module_rotation_omega_rad_s"] = w_rot
        expl.append((w_rot, 0.0))
        names.append("module rotation on the tether lever")
    rk4_extra = math.inf
    delta_b = cc.max_penetration
    n = cc.exponent
    node_mass_min, module_corner_mass = terms.node_mass_min, terms.module_corner_mass
    if fm.contact:
        kc = n * cc.node_stiffness * delta_b ** (n - 1.0)
        w_c = math.sqrt(kc / node_mass_min)
        out["node_contact_omega_rad_s"] = w_c
        expl.append((w_c, 0.0))
        names.append("node Hertz contact at the penetration bound")
        rate = cc.node_damping / node_mass_min
        rk4_extra = min(rk4_extra, 2.78 / max(rate, 1e-300))
        if fm.friction:
            fn = cc.node_stiffness * delta_b**n
            fr = fn * cc.mu_static * cc.tanh_gain / node_mass_min
            out["node_friction_rate_1_s"] = fr
            rk4_extra = min(rk4_extra, 2.78 / fr)
    if fm.module_contact:
        kc = n * cc.module_stiffness * delta_b ** (n - 1.0)
        w_c = math.sqrt(kc / module_corner_mass)
        out["module_contact_omega_rad_s"] = w_c
        expl.append((w_c, 0.0))
        names.append("module Hertz contact at the penetration bound")
        rate = cc.module_damping / module_corner_mass
        rk4_extra = min(rk4_extra, 2.78 / max(rate, 1e-300))
        if fm.friction:
            fn = cc.module_stiffness * delta_b**n
            fr = fn * cc.mu_static * cc.tanh_gain / module_corner_mass
            rk4_extra = min(rk4_extra, 2.78 / fr)
    se = {"tether mode": symplectic_euler_limit(omega, zeta)}
    rk = {"tether mode": rk4_limit(omega, zeta), "explicit contact damping/friction": rk4_extra}
    for name, (w, z) in zip(names, expl, strict=True):
        se[name] = symplectic_euler_limit(w, z)
        rk[name] = rk4_limit(w, z)
    be = {k: v for k, v in se.items() if k != "tether mode"} or {"none": math.inf}
    for method, table in (("symplectic_euler", se), ("rk4", rk), ("implicit_euler", be)):
        key = min(table, key=lambda k: table[k])
        out[method] = float(table[key])
        limiting[method] = key
    return out
