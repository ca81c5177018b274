"""``bolas fsw run --param NAME=VALUE``: values parse as JSON where they can, else as text;
a malformed item is refused with the item named (DESIGN.md errors: name what was wrong)."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fsw.flight.cli import parse_params


def test_values_parse_as_json_else_text() -> None:
    assert parse_params(["capture.SEPARATION_MAX_S=3", "a.B=true", "a.C=x1"]) == [
        ("capture.SEPARATION_MAX_S", 3),
        ("a.B", True),
        ("a.C", "x1"),
    ]


@pytest.mark.parametrize("item", ["NOVALUE", "=3", ""])
def test_malformed_items_are_refused_by_name(item: str) -> None:
    with pytest.raises(ValueError, match="expected NAME=VALUE"):
        parse_params([item])


@given(
    st.from_regex(r"[a-z]{1,8}\.[A-Z_]{1,8}", fullmatch=True),
    st.floats(allow_nan=False, allow_infinity=False),
)
def test_any_finite_number_round_trips(name: str, value: float) -> None:
    ((n, v),) = parse_params([f"{name}={value!r}"])
    assert n == name and v == value
