"""Short-horizon machinery: a converged reference of a different method, error and order,
and a refusal to judge against an unconverged reference."""

from __future__ import annotations

import numpy as np
import pytest

from sim.accuracy import short_horizon as sh
from sim.accuracy.plant import merge
from sim.peers.compare import TAUT_SPIN

T_S = 0.05


def test_order_fit_and_unconverged_reference_is_refused() -> None:
    assert sh.order([4e-6, 2e-6, 1e-6], [4e-3, 2e-3, 1e-3]) == pytest.approx(1.0)
    assert sh.order([2e-6, 1e-6], [4e-6, 1e-6]) == pytest.approx(2.0)
    ref = {"converged": False, "halving_differences_m": [1e-3], "tol_m": 1e-5, "x": 0}
    with pytest.raises(ValueError, match="not converged"):
        sh.error_m(np.zeros((2, 3)), ref)


def test_taut_star_symplectic_euler_against_richardson_implicit_euler() -> None:
    """Reference: Richardson-extrapolated tree-implicit Euler (a different, second-order
    method) on the smooth taut spinning star, converged (halvings agree to 2e-8 m, below
    the errors judged). The IMEX symplectic Euler is within 1 mm at 10–2.5 µs with
    measured order ≥ 0.7 (theory 1);
    a candidate with 4× the Young's modulus (a wrong model) misses by more than 1 mm."""
    ref = sh.reference(
        "tether-snap", TAUT_SPIN, "implicit_euler", 2e-5, T_S, tol_m=2e-8, halvings=8
    )
    assert ref["converged"], ref["halving_differences_m"]  # far below the errors judged
    res = sh.measure("tether-snap", TAUT_SPIN, "symplectic_euler", [1e-5, 5e-6, 2.5e-6], ref)
    assert max(res["error_m"]) <= sh.GOAL_M
    assert res["order"] >= 0.7, res
    stiff = merge(TAUT_SPIN, {"tether": {"youngs_modulus_pa": 100e9}})
    x = sh.positions_at("tether-snap", stiff, "symplectic_euler", 2e-6, T_S)
    assert sh.error_m(x, ref) > sh.GOAL_M
