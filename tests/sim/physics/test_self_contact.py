"""Tether self-contact (capsule–capsule Hertz + damping on node–node segments)."""

from __future__ import annotations

import numpy as np
import pytest

from sim.physics import run
from sim.physics.compile import compile_scene
from sim.scenes.schema import Scene


def _crossing(self_contact: bool, method: str = "symplectic_euler"):
    """Two arms whose middle segments (nodes 1–2 along x, nodes 4–5 along y) cross with
    centre lines 1.5 r apart (capsules of radius r overlap by 0.5 r) and close at 0.2 m/s.
    Tether elasticity off, so the only force in play is self-contact; every segment is
    slack (no strain guard)."""
    scene = Scene.model_validate(
        {
            "name": "crossing",
            "horizon_s": 1e-3,
            "tether": {"arms": 2, "nodes_per_arm": 3},
            "target": {"kind": "none"},
            "forces": {
                "drag": False,
                "tether_damping": False,
                "tether_elastic": False,
                "self_contact": self_contact,
            },
            "integrator": {"method": method, "dt_s": 1e-6},
        }
    )
    model, s = compile_scene(scene)
    d = 1.5 * model.node_radius
    o7, o8 = s.x[7] - s.x[3], s.x[8] - s.x[6]
    s.v[:] = 0.0
    s.x[0] = (0.0, 0.0, 0.3)
    s.x[1], s.x[2], s.x[3] = (-0.05, 0.0, 0.0), (0.05, 0.0, 0.0), (0.3, 0.0, 0.2)
    s.x[4], s.x[5], s.x[6] = (0.0, -0.05, d), (0.0, 0.05, d), (0.0, 0.3, 0.2)
    s.x[7], s.x[8] = s.x[3] + o7, s.x[6] + o8
    s.v[1] = s.v[2] = (0.01, 0.0, 0.1)
    s.v[4] = s.v[5] = (0.0, 0.02, -0.1)
    return model, s


def _momenta(model, s):
    p = (model.mass[:, None] * s.v).sum(axis=0)
    h = (model.mass[:, None] * np.cross(s.x, s.v)).sum(axis=0) + s.L.sum(axis=0)
    return p, h


@pytest.mark.parametrize("method", ["symplectic_euler", "implicit_euler"])
def test_self_contact_pushes_apart_and_conserves_momentum(method: str) -> None:
    """Reference: Newton's third law. The capsule force acts along the line between the
    closest points and is split over each segment's two nodes by the closest-point
    weights, so total linear and angular momentum stay constant (to round-off) while the
    approach speed (0.2 m/s) is removed; without self-contact the segments pass through
    each other at unchanged speed."""
    model, s = _crossing(True, method)
    assert "self_contact" in model.report.models_on
    p0, h0 = _momenta(model, s)
    run.step(model, s, 2000)
    p1, h1 = _momenta(model, s)
    scale_p = float(np.abs(model.mass[:, None] * 0.1).sum())
    assert np.abs(p1 - p0).max() < 1e-12 * scale_p
    assert np.abs(h1 - h0).max() < 1e-12 * scale_p
    closing = s.v[1, 2] - s.v[4, 2]  # was 0.2 m/s
    assert closing < 0.05
    off, s_off = _crossing(False, method)
    run.step(off, s_off, 2000)
    assert s_off.v[1, 2] - s_off.v[4, 2] == pytest.approx(0.2)


def test_self_contact_refused_with_rk4() -> None:
    """RK4 does not integrate self-contact: the scene is refused naming the fields."""
    with pytest.raises(ValueError, match=r"self_contact.*rk4"):
        _crossing(True, "rk4")
