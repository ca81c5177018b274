"""Fault flags and run configuration: clear errors for bad input (hypothesis)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.sitl.config import FAULT_KINDS, Fault, SitlConfig, parse_fault


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("lose-module=2@3.5", Fault(kind="lose-module", module=2, t_s=3.5)),
        ("radio-outage=10-20", Fault(kind="radio-outage", t_s=10.0, until_s=20.0)),
        ("wheel-stuck=1:2@4", Fault(kind="wheel-stuck", module=1, axis=2, t_s=4.0)),
        ("wheel-stuck=3", Fault(kind="wheel-stuck", module=3)),
        ("nozzle-stuck-open=2@1e1", Fault(kind="nozzle-stuck-open", module=2, t_s=10.0)),
        ("nozzle-dead=3", Fault(kind="nozzle-dead", module=3)),
        ("battery-cell=1@60", Fault(kind="battery-cell", module=1, t_s=60.0)),
    ],
)
def test_parse_valid(text: str, expected: Fault) -> None:
    """Every documented form parses to the fault it names."""
    assert parse_fault(text) == expected


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("lose-module=4@1", "lose-module=ID@T"),
        ("lose-module=1", "lose-module=ID@T"),
        ("radio-outage=5-2", "must be after start"),
        ("wheel-stuck=1:3", "wheel-stuck=ID[:AXIS][@T]"),
        ("explode=1", "unknown fault"),
        ("nozzle-dead", "unknown fault"),
    ],
)
def test_parse_invalid_names_the_flag(text: str, words: str) -> None:
    """A bad flag raises ValueError (exit 2) naming the flag and the expected form."""
    with pytest.raises(ValueError, match=None) as info:
        parse_fault(text)
    assert words in str(info.value)


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=40))
def test_parse_never_crashes(text: str) -> None:
    """Any text either parses to a Fault of a known kind or raises ValueError."""
    try:
        fault = parse_fault(text)
    except ValueError:
        return
    assert fault.kind in FAULT_KINDS
    assert parse_fault(fault.label()) == fault or fault.kind == "nozzle-dead"


def test_config_rejects_bad_values() -> None:
    """Out-of-range options are refused naming the field."""
    with pytest.raises(ValueError, match="frame_hz"):
        SitlConfig(frame_hz=0.0)
    with pytest.raises(ValueError, match="start"):
        SitlConfig(start="midway")  # type: ignore[arg-type]
