"""Varied names onto the scene schema: aliases (documented table) and dotted paths."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import BaseModel

from sim.campaign.engine import build_spec
from sim.campaign.plan import Plan, merge
from sim.campaign.scene_paths import ALIASES, overrides_for, resolve
from sim.scenes import load_scene
from sim.scenes.schema import Scene


def _base(name: str) -> dict:
    return load_scene(name).model_dump(mode="json")


def test_spin_alias_scales_the_scene_spin_axis() -> None:
    """target.spin_deg_s = 4 on capture-spin (ω = [1, 0.5, 0.2] deg/s): ω becomes
    4 · ω/|ω| — same axis, magnitude 4 deg/s."""
    t = resolve("target.spin_deg_s")
    ov = overrides_for([t], {"target.spin_deg_s": 4.0}, _base("capture-spin"))
    w = ov["target"]["omega_T_deg_s"]
    assert math.isclose(math.hypot(*w), 4.0, rel_tol=1e-12)
    n = math.sqrt(1 + 0.25 + 0.04)
    for got, axis in zip(w, (1 / n, 0.5 / n, 0.2 / n), strict=True):
        assert math.isclose(got, 4.0 * axis, rel_tol=1e-12)


def test_spin_alias_on_a_still_target_uses_z() -> None:
    """capture-still's target does not spin: the documented default axis +z of T."""
    ov = overrides_for(
        [resolve("target.spin_deg_s")], {"target.spin_deg_s": 2.5}, _base("capture-still")
    )
    assert ov["target"]["omega_T_deg_s"] == [0.0, 0.0, 2.5]


def test_speed_and_distance_aliases() -> None:
    """approach.speed_m_s scales initial.velocity_I_m_s (+y, 15 m/s in capture-still);
    approach.distance_m scales initial.hub_position_I_m (at (0, -1.5, 0))."""
    ts = [resolve("approach.speed_m_s"), resolve("approach.distance_m")]
    ov = overrides_for(ts, {"approach.speed_m_s": 7.0, "approach.distance_m": 3.0},
                       _base("capture-still"))  # fmt: skip
    assert ov["initial"]["velocity_I_m_s"] == [0.0, 7.0, 0.0]
    assert ov["initial"]["hub_position_I_m"] == [0.0, -3.0, 0.0]
    scene = Scene.model_validate(merge(load_scene("capture-still").model_dump(), ov))
    assert scene.initial.velocity_I_m_s == (0.0, 7.0, 0.0)


def test_every_alias_names_a_real_schema_field() -> None:
    for name, alias in ALIASES.items():
        table, field = alias.field
        assert field in Scene.model_fields[table].annotation.model_fields, name


def test_dotted_paths_and_vector_components() -> None:
    """A real path sets that field; [k] sets one component and keeps the others."""
    ts = [resolve("target.mass_kg"), resolve("target.omega_T_deg_s[1]")]
    ov = overrides_for(ts, {"target.mass_kg": 50.0, "target.omega_T_deg_s[1]": 9.0},
                       _base("capture-spin"))  # fmt: skip
    assert ov["target"] == {"mass_kg": 50.0, "omega_T_deg_s": [1.0, 9.0, 0.2]}


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("target.spin", "'spin' is not a field of target"),
        ("approach.angle_deg", "'approach' is not a field of the scene"),
        ("target", "is a table"),
        ("target.mass_kg[0]", "is not a vector"),
        ("target.omega_T_deg_s[3]", "index 3"),
        ("target.mass_kg.x", "has no fields"),
        ("target..mass_kg", "expected a dotted scene path"),
    ],
)
def test_bad_names_are_refused_by_name(name: str, expected: str) -> None:
    with pytest.raises(ValueError) as info:
        resolve(name)
    assert repr(name) in str(info.value) and expected in str(info.value)


def test_values_outside_the_schema_are_refused_before_running() -> None:
    """A grid over tether.arms reaching 9 (schema: le=8) is refused up front, naming the
    spec and the value; a uniform over a float field is checked at its middle."""
    with pytest.raises(ValueError, match=r"tether\.arms=grid.*9\.0"):
        build_spec("capture-still", ["tether.arms=grid(3,9,4)"], runs=4, seed=0)
    with pytest.raises(ValueError, match=r"target\.mass_kg=uniform"):
        build_spec("capture-still", ["target.mass_kg=uniform(-10,-1)"], runs=4, seed=0)
    with pytest.raises(ValueError, match="--runs: required"):
        build_spec("capture-still", ["target.mass_kg=uniform(1,2)"], runs=None, seed=0)


def test_all_grid_campaign_defaults_to_one_case_per_point() -> None:
    """Only grids varied and no --runs: one case per grid point, in linspace order."""
    spec = build_spec("capture-still", ["target.mass_kg=grid(100,300,3)"], runs=None, seed=0)
    assert spec.runs == 3
    plan = Plan(spec)
    assert [plan.case(i).params["target.mass_kg"] for i in range(3)] == [100.0, 200.0, 300.0]


_segments = st.sampled_from(
    ["target", "initial", "mass_kg", "omega_T_deg_s", "velocity_I_m_s", "spin_deg_s", "x", "_a"]
)


@settings(deadline=None, max_examples=200)
@given(st.lists(_segments, min_size=1, max_size=4), st.one_of(st.none(), st.integers(0, 5)))
def test_any_dotted_name_resolves_to_a_field_or_is_refused_by_name(parts, index) -> None:
    """Random dotted names: either a real leaf field of the schema (then its overrides
    validate) or a ValueError quoting the name — never another error."""
    name = ".".join(parts) + ("" if index is None else f"[{index}]")
    try:
        t = resolve(name)
    except ValueError as error:
        assert repr(name) in str(error)
        return
    if t.alias is None:
        node = Scene.model_fields[t.path[0]].annotation
        for p in t.path[1:]:
            node = node.model_fields[p].annotation
        assert not (isinstance(node, type) and issubclass(node, BaseModel))
