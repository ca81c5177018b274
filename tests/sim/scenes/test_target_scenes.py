"""Targets beyond the cube (issue 17): built-in scenes of a box bus, a rocket body and an
irregular polyhedron, each spinning; the flight software maps each from vision alone."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from sim.physics.compile import compile_scene
from sim.scenes.loader import load_scene
from sim.sitl.config import SitlConfig
from sim.sitl.runner import SitlRun

SCENES = ("box-bus", "rocket-body", "polyhedron-debris")


def test_the_targets_are_what_they_say() -> None:
    """Box bus 2 × 1 × 1 m; rocket body 24 side facets, 1.2 m across its vertex circle,
    3 m long; polyhedron ≥ 20 vertices, all on its hull; each spins at |ω| > 0."""
    dims = {}
    for name in SCENES:
        scene = load_scene(name)
        model, _ = compile_scene(scene)
        v = np.asarray(model.vertices)
        hull = ConvexHull(v)
        assert len(hull.vertices) == len(v)
        dims[name] = (np.ptp(v, axis=0), len(v), hull)
        assert np.linalg.norm(scene.target.omega_T_deg_s) > 0.0
    np.testing.assert_allclose(dims["box-bus"][0], [2.0, 1.0, 1.0])
    ext, n, hull = dims["rocket-body"]
    assert n == 48 and ext[0] == pytest.approx(3.0)
    # side facets: hull facet normals with no x component, merged by plane (24 of them)
    side = {tuple(np.round(e[:3], 6)) for e in hull.equations if abs(e[0]) < 1e-9}
    assert len(side) == 24
    assert np.max(
        np.hypot(*np.asarray(load_scene("rocket-body").target.vertices_T_m)[:, 1:].T)
    ) == (pytest.approx(0.6))
    assert dims["polyhedron-debris"][1] >= 20


@pytest.mark.parametrize("name", SCENES)
def test_each_target_is_mapped_on_its_surface(name: str) -> None:
    """Latched start, 20 s of mapping: the modules' maps (no shape told) lie on the true
    surface of each target — RMS ≤ 1 cm and p95 ≤ 2 cm with the vision board's stated
    noise (depth 2 mm, pose 5 mm / 2 mrad, ``sim.devices.vision``)."""
    cfg = SitlConfig(scene=name, start="latched", mapping_s=20.0, disposal_s=2.0, max_s=60.0,
                     plots=False, required_coverage=0.0)  # fmt: skip
    s = SitlRun(cfg, None, progress=False).run()
    m = s["map"]
    assert m["points"] > 0 and m["rms_m"] <= 0.01 and m["p95_m"] <= 0.02, m
