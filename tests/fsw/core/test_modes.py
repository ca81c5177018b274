"""Mode table: exactly the documented transitions are allowed; the rest are rejected
with an event and change nothing (reference: SPEC.md §1 sequence + fsw/core/modes.py rules)."""

from __future__ import annotations

import itertools

import pytest

from fsw.core.component import Services
from fsw.core.modes import SEQUENCE, Mode, ModeManager, check_transition

ORDER = {m: i for i, m in enumerate(SEQUENCE)}


def _documented(current: Mode, target: Mode, safe_from: Mode | None) -> bool:
    """The rule as written in the module docstring, recomputed independently."""
    if target is current or target is Mode.SAFE:
        return True
    if current is Mode.SAFE:
        if target in (Mode.STOWED, Mode.CAPTURE):
            return False
        return safe_from is None or ORDER[target] <= ORDER[safe_from]
    if ORDER[target] == ORDER[current] + 1:
        return True
    return current is Mode.CAPTURE and target is Mode.APPROACH


@pytest.mark.parametrize("safe_from", [None, *SEQUENCE])
def test_every_pair_follows_the_documented_rule(safe_from: Mode | None) -> None:
    """All 81 (current, target) pairs, for every mode SAFE may have been entered from."""
    for current, target in itertools.product(Mode, Mode):
        allowed = check_transition(current, target, safe_from) is None
        assert allowed == _documented(current, target, safe_from), (current, target, safe_from)


def test_mission_sequence_then_safe_and_recovery() -> None:
    """Walk the sequence; SAFE from LATCHED; recovery cannot jump ahead to MAPPING but may
    return to LATCHED; illegal requests raise TRANSITION_REJECTED and keep the mode."""
    services = Services.create()
    modes = ModeManager(services)
    changes: list[tuple[Mode, Mode]] = []
    modes.on_change(lambda old, new: changes.append((old, new)))
    for m in SEQUENCE[1:6]:  # up to LATCHED
        assert modes.request(m)
    assert modes.mode is Mode.LATCHED
    assert not modes.request(Mode.DISPOSAL)  # skips MAPPING
    assert modes.mode is Mode.LATCHED
    assert modes.request(Mode.SAFE, "FDIR")
    assert not modes.request(Mode.MAPPING)  # past the pre-SAFE mode
    assert not modes.request(Mode.CAPTURE)
    assert not modes.request("WARP")
    assert modes.mode is Mode.SAFE
    assert modes.request(Mode.LATCHED)
    names = services.events.names()
    assert names.count("modes.TRANSITION_REJECTED") == 4
    assert "modes.ENTERED_SAFE" in names
    rejected = [r.text for r in services.events.records() if r.name == "TRANSITION_REJECTED"]
    assert "LATCHED -> DISPOSAL is not allowed" in rejected[0]
    assert "recovery may not go past it" in rejected[1]
    assert "unknown mode 'WARP'" in rejected[3]
    assert changes[-1] == (Mode.SAFE, Mode.LATCHED)
    assert services.telemetry.channel("modes.MODE").value == "LATCHED"
