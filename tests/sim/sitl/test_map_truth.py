"""The SITL's map judge (``sim.sitl.map_truth``) against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from sim.devices.plant import cube_vertices
from sim.sitl.map_truth import map_truth, surface_distance, surface_samples

CUBE = cube_vertices(1.0)


def _face_grid(offset_m: float = 0.0, half: float = 0.5, step: float = 0.01) -> np.ndarray:
    g = np.arange(-half, half + 1e-9, step)
    return np.array([(x, y, -0.5 - offset_m) for x in g for y in g])


def test_samples_are_on_the_surface_and_uniform_by_area() -> None:
    """Samples lie on the unit cube's faces, each face holding 1/6 of them (±3 σ of the
    binomial count); on a 2 × 1 × 1 box the big faces hold 4/10 + 4/10 and the ends 2/10."""
    s = surface_samples(CUBE, 60_000)
    assert np.allclose(np.abs(s).max(axis=1), 0.5)
    face = np.argmax(np.abs(s), axis=1) * 2 + (s[np.arange(len(s)), np.argmax(np.abs(s), 1)] < 0)
    frac = np.bincount(face, minlength=6) / len(s)
    assert np.all(np.abs(frac - 1 / 6) < 3 * np.sqrt(1 / 6 * 5 / 6 / len(s)))
    box = CUBE * np.array([2.0, 1.0, 1.0])
    s = surface_samples(box, 60_000)
    ends = np.mean(np.isclose(np.abs(s[:, 0]), 1.0))
    assert abs(ends - 0.2) < 3 * np.sqrt(0.2 * 0.8 / len(s))


def test_one_face_mapped_is_one_sixth_and_offsets_are_measured() -> None:
    """A dense grid on one face: coverage 1/6, plus at most the 4 edge strips of width r on
    the next faces the radius reaches round the edges ((1 + 4 r) / 6 for a unit cube; MC
    error 0.3 %); RMS = p95 = 0 on the face; the face's inner 0.9 × 0.9 m 5 mm outside or
    inside: RMS = p95 = 5 mm (a wrong pose or depth scale is seen); points in a wrong
    frame (a face patch moved onto the mid-plane z = 0) are 0.2–0.5 m off."""
    ok = map_truth(_face_grid(), CUBE, 0.02)
    assert 1 / 6 - 0.01 < ok["coverage"] < (1 + 4 * 0.02) / 6 + 0.01
    assert ok["rms_m"] < 1e-12 and ok["p95_m"] < 1e-12
    for off in (0.005, -0.005):
        m = map_truth(_face_grid(off, half=0.45), CUBE, 0.02)
        assert m["rms_m"] == pytest.approx(0.005, abs=1e-6)
        assert m["p95_m"] == pytest.approx(0.005, abs=1e-6)
    wrong = _face_grid(half=0.3) * np.array([1.0, 1.0, 0.0])  # the mid-plane z = 0
    assert map_truth(wrong, CUBE, 0.02)["rms_m"] > 0.2


def test_distance_inside_is_exact() -> None:
    """Inside the hull the distance is to the nearest face: (0, 0, 0.3) is 0.2 from +z."""
    assert surface_distance(np.array([[0.0, 0.0, 0.3]]), CUBE)[0] == pytest.approx(0.2)


def test_empty_map() -> None:
    assert map_truth(np.zeros((0, 3)), CUBE, 0.02) == {
        "coverage": 0.0, "rms_m": None, "p95_m": None, "points": 0,
    }  # fmt: skip
