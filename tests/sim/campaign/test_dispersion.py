"""Dispersion specs: valid specs sample inside their bounds, invalid ones are refused by
name (hypothesis property tests; the reference is each distribution's definition)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.campaign.dispersion import Choice, Grid, Normal, Uniform, case_values, parse, parse_all

finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
names = st.sampled_from(["target.mass_kg", "target.spin_deg_s", "target.omega_T_deg_s[2]"])


@settings(deadline=None, max_examples=100)
@given(names, finite, finite, st.integers(0, 2**32))
def test_uniform_samples_within_bounds(name: str, a: float, b: float, seed: int) -> None:
    """uniform(low, high) draws lie in [low, high) (numpy's Generator.uniform)."""
    lo, hi = min(a, b), max(a, b)
    if lo == hi:
        hi = lo + 1.0
    d = parse(f"{name}=uniform({lo!r},{hi!r})")
    assert isinstance(d.dist, Uniform) and d.name == name
    rng = np.random.default_rng(seed)
    xs = [d.dist.draw(rng) for _ in range(50)]
    assert all(lo <= x <= hi for x in xs)
    assert parse(d.canonical()) == d  # the stored text parses back to the same spec


@settings(deadline=None, max_examples=60)
@given(finite, st.floats(1e-6, 1e3), st.integers(0, 2**32))
def test_normal_mean_and_spread(mu: float, sigma: float, seed: int) -> None:
    """normal(mu, sigma): 2000 draws have mean within 5 standard errors of mu."""
    d = parse(f"x.y=normal({mu!r}, {sigma!r})")
    assert isinstance(d.dist, Normal)
    rng = np.random.default_rng(seed)
    xs = np.array([d.dist.draw(rng) for _ in range(2000)])
    assert abs(xs.mean() - mu) < 5 * sigma / math.sqrt(2000)


@settings(deadline=None, max_examples=60)
@given(
    st.lists(
        st.one_of(st.integers(-1000, 1000), st.sampled_from(["rk4", "implicit_euler"])),
        min_size=1,
        max_size=6,
    ),
    st.integers(0, 2**32),
)
def test_choice_draws_listed_values(values: list, seed: int) -> None:
    """choice(a, b, …) returns one of the listed values, of the listed type."""
    d = parse(f"integrator.method=choice({', '.join(str(v) for v in values)})")
    assert isinstance(d.dist, Choice) and d.dist.values == values
    rng = np.random.default_rng(seed)
    for _ in range(20):
        assert d.dist.draw(rng) in values


@settings(deadline=None, max_examples=60)
@given(finite, finite, st.integers(2, 50))
def test_grid_points_are_linspace(a: float, b: float, n: int) -> None:
    """grid(start, stop, num) is numpy.linspace(start, stop, num): ends included."""
    if a == b:
        b = a + 1.0
    d = parse(f"horizon_s=grid({a!r},{b!r},{n})")
    assert isinstance(d.dist, Grid)
    pts = d.dist.points()
    assert len(pts) == n and pts[0] == a and pts[-1] == b
    assert pts == [float(v) for v in np.linspace(a, b, n)]


def test_grids_form_a_product_cycled_by_index() -> None:
    """Two grids of 3 and 2 points: cases 0..5 visit the 6 points once (last fastest),
    case 6 starts over; random names are drawn from the generator only."""
    ds = parse_all(["a.b=grid(0,2,3)", "c.d=grid(10,20,2)", "e.f=uniform(0,1)"])
    pts = [case_values(ds, i, np.random.default_rng(0)) for i in range(7)]
    assert [(p["a.b"], p["c.d"]) for p in pts[:6]] == [
        (0.0, 10.0), (0.0, 20.0), (1.0, 10.0), (1.0, 20.0), (2.0, 10.0), (2.0, 20.0),
    ]  # fmt: skip
    assert (pts[6]["a.b"], pts[6]["c.d"]) == (0.0, 10.0)
    assert all(0.0 <= p["e.f"] < 1.0 for p in pts)


@pytest.mark.parametrize(
    ("spec", "expected"),
    [
        ("target.mass_kg", "not understood"),
        ("target.mass_kg=uniform(1)", "uniform takes 2 arguments (low, high), got 1"),
        ("target.mass_kg=uniform(5,1)", "low < high"),
        ("target.mass_kg=uniform(1,1)", "low < high"),
        ("target.mass_kg=uniform(0,inf)", "finite"),
        ("target.mass_kg=normal(1,0)", "sigma"),
        ("target.mass_kg=normal(1,-2)", "sigma"),
        ("target.mass_kg=grid(0,1,1)", "num"),
        ("target.mass_kg=grid(0,1,2.5)", "num"),
        ("target.mass_kg=grid(3,3,4)", "start != stop"),
        ("target.mass_kg=choice()", "values"),
        ("target.mass_kg=lognormal(0,1)", "unknown distribution 'lognormal'"),
        ("target.mass_kg=uniform(a,b)", "must be a number"),
        ("target.mass_kg=uniform(1,2", "not understood"),
        ("9lives=uniform(0,1)", "not understood"),
    ],
)
def test_invalid_specs_name_the_spec_and_the_expectation(spec: str, expected: str) -> None:
    """Every malformed spec is a ValueError quoting the spec and saying what was expected."""
    with pytest.raises(ValueError) as info:
        parse(spec)
    assert repr(spec) in str(info.value)
    assert expected in str(info.value)


def test_a_name_varied_twice_is_refused() -> None:
    with pytest.raises(ValueError, match="already varied"):
        parse_all(["a.b=uniform(0,1)", "a.b=normal(0,1)"])


@settings(deadline=None, max_examples=300)
@given(st.text(max_size=40))
def test_any_text_parses_or_is_a_named_value_error(text: str) -> None:
    """Arbitrary text never crashes the parser: a Dispersion, or a ValueError naming it."""
    try:
        d = parse(text)
    except ValueError as error:
        assert "--vary" in str(error)
    else:
        assert d.name and parse(d.canonical()) == d
