"""Scene files: built-ins load, bad scenes are rejected naming the field (hypothesis)."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from sim.scenes import builtin_names, load_scene
from sim.scenes.schema import Scene


def test_builtins_load_and_match_spec() -> None:
    """Reference: SPEC §3.6 — 1.15 m cube, 15 m/s along +y, spin [1, 0.5, 0.2] deg/s."""
    assert {"capture-still", "capture-spin", "tether-snap", "tether-free"} <= set(builtin_names())
    spin = load_scene("capture-spin")
    assert spin.target.half_extents_m == (0.575, 0.575, 0.575)
    assert spin.initial.velocity_I_m_s == (0.0, 15.0, 0.0)
    assert spin.target.omega_T_deg_s == (1.0, 0.5, 0.2)
    assert load_scene("capture-still").target.omega_T_deg_s == (0.0, 0.0, 0.0)
    free = load_scene("tether-free")
    assert not free.forces.tether_damping and not free.forces.contact
    assert free.target.kind == "none"


def test_load_from_path(tmp_path: Path) -> None:
    """Reference: the loader's contract — a TOML path loads like a built-in name."""
    p = tmp_path / "mine.toml"
    p.write_text('name = "mine"\nhorizon_s = 0.1\n[tether]\nnodes_per_arm = 7\n')
    scene = load_scene(p)
    assert scene.name == "mine" and scene.tether.nodes_per_arm == 7
    with pytest.raises(FileNotFoundError, match="no-such"):
        load_scene(tmp_path / "no-such.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(ValueError, match="invalid TOML"):
        load_scene(bad)


# (section, field, a bad value) — every one must be rejected with the field named
BAD_FIELDS = [
    ("tether", "nodes_per_arm", st.integers(max_value=0)),
    ("tether", "youngs_modulus_pa", st.floats(max_value=0.0)),
    ("tether", "damping_ratio", st.floats(max_value=-1e-9)),
    ("tether", "diameter_m", st.floats(min_value=0.1, exclude_min=True, allow_infinity=False)),
    ("modules", "mass_kg", st.floats(max_value=0.0)),
    ("target", "mass_kg", st.floats(max_value=0.0)),
    (
        "target",
        "kind",
        st.text(min_size=1).filter(lambda s: s not in ("dynamic", "kinematic", "none")),
    ),
    ("contact", "node_stiffness", st.floats(max_value=0.0)),
    ("contact", "mu_static", st.floats(min_value=5.0, exclude_min=True, allow_infinity=False)),
    ("integrator", "dt_s", st.floats(max_value=0.0)),
    ("integrator", "method", st.sampled_from(["euler", "verlet", "rk45"])),
    ("initial", "extension", st.floats(min_value=1.2, exclude_min=True, allow_infinity=False)),
]


@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_bad_field_is_rejected_with_its_name(data: st.DataObject) -> None:
    """Reference: the schema's declared bounds — an out-of-range value for any listed field
    raises a ValidationError whose location names that field."""
    section, field, strategy = data.draw(st.sampled_from(BAD_FIELDS))
    value = data.draw(strategy)
    with pytest.raises(ValidationError) as err:
        Scene.model_validate({"name": "x", section: {field: value}})
    locs = [e["loc"] for e in err.value.errors()]
    assert any(field in loc for loc in locs), locs


@settings(max_examples=25, deadline=None)
@given(key=st.text(alphabet="abcdefghij_", min_size=3, max_size=12))
def test_unknown_keys_are_rejected(key: str) -> None:
    """Reference: the schema forbids extra keys (a typo is an error, not silently ignored)."""
    with pytest.raises(ValidationError) as err:
        Scene.model_validate({"name": "x", "tether": {key + "_zz": 1}})
    assert key + "_zz" in str(err.value)


@settings(max_examples=25, deadline=None)
@given(
    mu_s=st.floats(0.0, 5.0), mu_d=st.floats(0.0, 5.0),
    dt=st.floats(1e-7, 1e-2), horizon=st.floats(1e-3, 10.0),
)  # fmt: skip
def test_cross_field_rules(mu_s: float, mu_d: float, dt: float, horizon: float) -> None:
    """Reference: the physical rules μd ≤ μs and dt ≤ horizon — valid iff both hold, and
    a rejection names the offending field."""
    spec = {
        "name": "x",
        "horizon_s": horizon,
        "contact": {"mu_static": mu_s, "mu_dynamic": mu_d},
        "integrator": {"dt_s": dt},
    }
    ok = mu_d <= mu_s and dt <= horizon
    if ok:
        Scene.model_validate(spec)
    else:
        with pytest.raises(ValidationError) as err:
            Scene.model_validate(spec)
        text = str(err.value)
        assert ("mu_dynamic" in text) or ("dt_s" in text)


def test_hub_inside_target_rejected() -> None:
    """Reference: geometry — a star whose hub starts inside the box target is invalid."""
    with pytest.raises(ValidationError, match="hub_position_I_m"):
        Scene.model_validate({"name": "x", "initial": {"hub_position_I_m": [0.1, 0.0, 0.0]}})
