"""Event log: bounded ring with counters; formatting and listener errors never propagate."""

from __future__ import annotations

import pytest

from fsw.core.clock import SimulatedClock
from fsw.core.events import EventLog, EventSpec, Severity


def test_ring_keeps_newest_and_counts_drops() -> None:
    """Capacity 3, 5 events: the 3 newest are kept, 2 counted as dropped, per severity."""
    clock = SimulatedClock()
    log = EventLog(clock, capacity=3)
    spec = EventSpec(1, Severity.WARNING, "n = {n}")
    object.__setattr__(spec, "name", "N")
    for n in range(5):
        clock.advance(10)
        log.emit(0x0101, spec, "x", n=n)
    assert [r.text for r in log.records()] == ["n = 2", "n = 3", "n = 4"]
    assert [r.t_ns for r in log.records()] == [30, 40, 50]
    assert log.dropped == 2 and log.total == 5
    assert log.count_by_severity[Severity.WARNING] == 5
    assert log.records(Severity.ERROR) == []


def test_bad_format_and_bad_listener_are_contained() -> None:
    """A missing format field or a raising listener is counted; emit still logs."""
    log = EventLog(SimulatedClock())
    spec = EventSpec(2, Severity.INFO, "value {v:.1f}")

    def bad(record: object) -> None:
        raise RuntimeError("downlink down")

    log.subscribe(bad)
    rec = log.emit(0x0102, spec, "x")
    assert "format error" in rec.text and log.format_errors == 1 and log.listener_errors == 1
    assert len(log) == 1


def test_spec_validation() -> None:
    """Local ids outside 1..255 and positional format fields are declaration errors."""
    with pytest.raises(ValueError, match="local_id = 0"):
        EventSpec(0, Severity.INFO, "x")
    with pytest.raises(ValueError, match="fields must be named"):
        EventSpec(1, Severity.INFO, "x {}")
