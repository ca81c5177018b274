"""The plant kernels hold their recorded behaviour through refactors.

Reference: ``data/plant_reference.npz``, recorded by ``reference_data.py`` (see there for
when and from what). It guards restructuring, not physics: a change meant to alter the
physics re-records it. Positions within 1e-12 m up to 0.25 s, latch steps identical.

The cases are run the way the reference was recorded: all in one fresh process. In a
two-worker suite, where other tests had run the fast-math kernels in the same process
first, the implicit-Euler tether scenes came out 7e-12 m and 1.3e-4 m (the chaotic
tether-free one) off their recording by 0.25 s: the rounding of those kernels depends on
which compiled specialisations the process holds (most likely one for another array
layout, to which a C-contiguous call converts), not only on the code."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.sim.physics.reference_data import DATA, METHODS, SCENES, record_case

REF = np.load(DATA)
ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def fresh(tmp_path_factory: pytest.TempPathFactory) -> dict[str, np.ndarray]:
    """Every case, recorded now by ``reference_data.py`` in a process of its own."""
    out = tmp_path_factory.mktemp("reference") / "now.npz"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    script = ROOT / "tests" / "sim" / "physics" / "reference_data.py"
    subprocess.run([sys.executable, str(script), str(out)], env=env, check=True,
                   capture_output=True, timeout=1800)  # fmt: skip
    return dict(np.load(out))


@pytest.mark.parametrize("scene", SCENES)
@pytest.mark.parametrize("method", METHODS)
def test_positions_and_latches_match_the_recorded_reference(
    scene: str, method: str, fresh: dict[str, np.ndarray]
) -> None:
    x, latch = fresh[f"{scene}/{method}/x"], fresh[f"{scene}/{method}/latch_step"]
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
