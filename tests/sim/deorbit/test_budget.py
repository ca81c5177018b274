"""Propulsion budget: Tsiolkovsky Δv, burn time, manoeuvre plan, validators."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

import sim.deorbit.budget as budget
from sim.deorbit.budget import (
    G0_M_S2,
    burn_time_s,
    delta_v_m_s,
    mass_flow_kg_s,
    plan_manoeuvres,
    propellant_for_delta_v_kg,
)


def test_spec_module_delta_v_is_computed_not_quoted() -> None:
    """SPEC §2: m0 = 1.3 kg, mf = 1.24 kg, Isp = 0.6 s → g0 Isp ln(m0/mf) ≈ 0.278 m/s
    (the study's quoted 0.36-0.4 m/s does not follow from its own numbers)."""
    dv = delta_v_m_s(1.3, 1.24, 0.6)
    assert dv == pytest.approx(9.80665 * 0.6 * math.log(1.3 / 1.24), rel=1e-15)
    assert dv == pytest.approx(0.2780, abs=5e-4)
    assert not 0.36 <= dv <= 0.4


def test_propellant_inverts_the_rocket_equation() -> None:
    """Inverse: the propellant for the full Δv from m0 is exactly m0 - mf."""
    dv = delta_v_m_s(1.3, 1.24, 0.6)
    assert propellant_for_delta_v_kg(dv, 1.3, 0.6) == pytest.approx(0.06, rel=1e-12)


def test_burn_time_is_propellant_over_mass_flow() -> None:
    """Closed form: t = m_p g0 Isp / F — 60 g at Isp 0.6 s and 0.5 N burns in 0.706 s."""
    dv = delta_v_m_s(1.3, 1.24, 0.6)
    assert burn_time_s(dv, 1.3, 0.6, 0.5) == pytest.approx(0.06 * G0_M_S2 * 0.6 / 0.5, rel=1e-12)
    assert mass_flow_kg_s(0.5, 0.6) == pytest.approx(0.5 / (G0_M_S2 * 0.6), rel=1e-15)


def test_plan_is_additive_and_flags_shortfall() -> None:
    """Rocket equation is additive: burning Δv in parts uses the same propellant as at once;
    a manoeuvre beyond the remaining propellant is marked infeasible and uses none."""
    total = delta_v_m_s(1.3, 1.24, 0.6)
    steps = plan_manoeuvres([0.3 * total, 0.5 * total, 0.2 * total], 1.3, 1.24, 0.6, 0.5)
    assert all(s.feasible for s in steps)
    assert sum(s.propellant_kg for s in steps) == pytest.approx(0.06, rel=1e-12)
    assert steps[-1].propellant_left_kg == pytest.approx(0.0, abs=1e-12)
    over = plan_manoeuvres([0.2, 0.2], 1.3, 1.24, 0.6, 0.5)
    assert over[0].feasible and not over[1].feasible
    assert over[1].propellant_kg == 0.0
    assert over[1].propellant_left_kg == pytest.approx(over[0].propellant_left_kg)


def test_budget_module_imports_only_the_standard_library() -> None:
    """Flight code may copy budget.py: it imports no scipy, numpy or project module."""
    tree = ast.parse(Path(budget.__file__).read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            names.add((node.module or "").split(".")[0])
    assert names <= {"__future__", "math", "dataclasses", "collections"}


anyfloat = st.floats(allow_nan=True, allow_infinity=True)


@given(anyfloat, anyfloat, anyfloat)
def test_delta_v_validator(m0: float, mf: float, isp: float) -> None:
    """Validator property: Δv exists exactly for finite m0 > mf > 0 and Isp > 0; otherwise a
    ValueError names the offending field."""
    finite = all(math.isfinite(x) for x in (m0, mf, isp))
    valid = finite and m0 > mf > 0 and isp > 0
    if valid:
        assert delta_v_m_s(m0, mf, isp) > 0
    else:
        with pytest.raises(ValueError, match=r"m0_kg|mf_kg|isp_s"):
            delta_v_m_s(m0, mf, isp)


@given(st.floats(min_value=0.01, max_value=100.0), st.floats(min_value=0.0, max_value=1.0))
def test_mass_must_shrink(mf: float, grow: float) -> None:
    """Validator property: mf ≥ m0 (no propellant, or mass gained) is rejected by name."""
    with pytest.raises(ValueError, match="mf_kg must be < m0_kg"):
        delta_v_m_s(mf, mf * (1.0 + grow), 60.0)


@given(st.lists(anyfloat, min_size=1, max_size=4))
def test_plan_validator(dvs: list[float]) -> None:
    """Validator property: a plan with any negative or non-finite Δv is rejected, naming its
    index; otherwise every step is reported."""
    bad = [i for i, v in enumerate(dvs) if not (math.isfinite(v) and v >= 0)]
    if bad:
        with pytest.raises(ValueError, match=rf"delta_vs_m_s\[{bad[0]}\]"):
            plan_manoeuvres(dvs, 1.3, 1.24, 60.0, 0.5)
    else:
        assert len(plan_manoeuvres(dvs, 1.3, 1.24, 60.0, 0.5)) == len(dvs)
