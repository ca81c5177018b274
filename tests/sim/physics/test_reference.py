"""The plant kernels hold their recorded behaviour through refactors.

Reference: ``data/plant_reference.npz``, recorded by ``reference_data.py`` (see there for
when and from what). It guards restructuring, not physics: a change meant to alter the
physics re-records it. Positions within 1e-12 m up to 0.25 s, latch steps identical."""

from __future__ import annotations

import numpy as np
import pytest

from tests.sim.physics.reference_data import DATA, METHODS, SCENES, record_case

REF = np.load(DATA)


@pytest.mark.parametrize("scene", SCENES)
@pytest.mark.parametrize("method", METHODS)
def test_positions_and_latches_match_the_recorded_reference(scene: str, method: str) -> None:
    x, latch = record_case(scene, method)
    ref_x = REF[f"{scene}/{method}/x"]
    ref_latch = REF[f"{scene}/{method}/latch_step"]
    assert x.shape == ref_x.shape
    assert float(np.abs(x - ref_x).max()) <= 1e-12
    assert latch.tolist() == ref_latch.tolist()


def test_the_comparison_sees_a_changed_model() -> None:
    """A 0.1 % stiffer contact moves capture-still's nodes far beyond the tolerance by
    0.25 s: the reference comparison can fail."""
    x, _ = record_case(
        "capture-still", "symplectic_euler", {"contact": {"node_stiffness": 1.001e6}}
    )
    ref_x = REF["capture-still/symplectic_euler/x"]
    assert float(np.abs(x - ref_x).max()) > 1e-9
