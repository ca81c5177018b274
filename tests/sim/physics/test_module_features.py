"""A module box against a target edge or vertex: the contacts its corners cannot see.

The target is a wedge whose ridge (an edge) is parallel to a module face; pressed onto
the ridge, no module corner is inside the target, so only the target-feature contacts
(``sim.physics.contact.box_features``) can push back.
"""

from __future__ import annotations

import numpy as np

from sim.physics import run
from sim.physics.compile import compile_scene
from sim.scenes import load_scene

RIDGE_Y = -0.3  # the wedge's ridge runs along z at x = 0, y = RIDGE_Y (T = I at t = 0)
WEDGE = [[0.0, RIDGE_Y, -1.0], [0.0, RIDGE_Y, 1.0]] + [
    [sx * 0.4, 0.1, sz * 1.0] for sx in (-1, 1) for sz in (-1, 1)
]


def _wedge_scene(overrides: dict) -> tuple:
    """capture-still with the wedge as a dynamic target (its vertex centroid at the origin
    of T), node contact and the tether's elasticity off: module 2 alone meets the ridge."""
    verts = np.array(WEDGE)
    base = {
        "target": {"shape": "polyhedron", "vertices_T_m": (verts - verts.mean(0)).tolist()},
        "forces": {"contact": False, "tether_elastic": False, "tether_damping": False},
    }
    for key, value in overrides.items():
        base.setdefault(key, {}).update(value) if isinstance(value, dict) else None
        if not isinstance(value, dict):
            base[key] = value
    model, state = compile_scene(load_scene("capture-still", base))
    ridge_T = verts[0] - verts.mean(0)
    return model, state, ridge_T


def test_face_pressed_on_a_ridge_is_pushed_back_with_hertz_force() -> None:
    """Reference: Hertz's law f = K δ^1.5 (SPEC §3.2) for the module's contact stiffness at
    each end of the ridge's chord through the box (a line contact carried by its two ends,
    as a face contact is by four corners), along the face's inward normal, symmetric (no
    torque about the module's centre); the reaction on the target is equal and opposite
    at the same points (momentum)."""
    model, state, ridge = _wedge_scene({})
    N = model.n_nodes
    delta = 0.002
    state.x[N + 1] = [ridge[0], ridge[1] - 0.05 + delta, 0.3]
    state.v[:] = 0.0
    F, tau, FT, tauT = run.forces(model, state)
    K = model.contact.module_stiffness
    np.testing.assert_allclose(F[N + 1], [0.0, -2 * K * delta**1.5, 0.0], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(tau[1], 0.0, atol=1e-9)
    np.testing.assert_allclose(FT, -F[N + 1], rtol=1e-12, atol=1e-9)
    d = state.x[N + 1] + [0.0, 0.05 - delta, 0.0] - state.tr  # contact point from the target
    np.testing.assert_allclose(tauT, -np.cross(d, F[N + 1]), rtol=1e-12, atol=1e-9)


def test_module_bounces_off_a_ridge_conserving_energy_and_momentum() -> None:
    """Reference: conservation laws — with contact damping and friction off the bounce is
    elastic (energy back to its start to the first-order integrator's error, module speed
    reversed), linear momentum of module + target conserved exactly; and the overlap stays
    at the Hertz scale (K δ^2.5 / 2.5 = ½ m v²: ~1 mm at 0.5 m/s), where corners alone let
    the face sink 5 cm onto the wedge's flanks."""
    model, state, ridge = _wedge_scene(
        {
            "horizon_s": 0.05,
            "forces": {"friction": False, "grippers": False, "thrusters": False},
            "tether": {"break_strain": 1.0},  # the slack arm's ends part; no force, no guard
            "contact": {"module_damping_n_s_m": 0.0},
        }
    )
    N = model.n_nodes
    shift = np.array([ridge[0], ridge[1] - 0.05 - 0.01, 0.3]) - state.x[N + 1]
    state.x += shift  # module 2's face 1 cm in front of the ridge, the star with it
    state.L[1] = 0.0
    state.v[:] = [0.0, 0.5, 0.0]
    e0 = run.energy(model, state).sum()
    p0, _ = run.momentum(model, state)
    stats = run.new_stats(model)
    run.step(model, state, round(0.05 / model.dt_s), stats)
    m = model.mass[N + 1]
    assert stats[3] == N + 1 and 0.5e-3 < stats[2] < 3e-3
    assert state.v[N + 1, 1] < -0.49
    assert abs(run.energy(model, state).sum() - e0) < 1e-4 * 0.5 * m * 0.5**2
    p1, _ = run.momentum(model, state)
    np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-12)
