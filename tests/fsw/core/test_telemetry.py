"""Telemetry channels: latest value, timestamp from the clock, write count, limit state."""

from __future__ import annotations

import pytest

from fsw.core.clock import SimulatedClock
from fsw.core.telemetry import Limits, LimitState, TelemetrySpec, TelemetryStore, TlmType


def test_channel_keeps_latest_value_time_and_count() -> None:
    """Each write replaces the value, stamps the clock time and bumps seq."""
    clock = SimulatedClock()
    store = TelemetryStore(clock)
    spec = TelemetrySpec(1, TlmType.F64, "V", "bus", Limits(5.0, 6.0, 8.0, 8.4))
    ch = store.register(0x2001, "eps.V", spec)
    assert ch.limit_state() is LimitState.UNKNOWN
    for t, v, state in ((10, 7.0, "nominal"), (20, 5.5, "yellow"), (30, 4.9, "red")):
        clock.advance_to(t)
        ch.set(v)
        assert (ch.value, ch.t_ns, ch.limit_state().value) == (v, t, state)
    assert ch.seq == 3 and store.channel("eps.V") is ch and store.channel(0x2001) is ch
    with pytest.raises(ValueError, match=r"already registered as eps\.V"):
        store.register(0x2001, "eps.W", spec)
    with pytest.raises(ValueError, match=r"'eps\.X': no such channel"):
        store.channel("eps.X")


def test_limits_must_be_ordered_and_finite() -> None:
    """red_low <= yellow_low <= yellow_high <= red_high, all finite."""
    with pytest.raises(ValueError, match="expected red_low <= yellow_low"):
        Limits(red_low=3.0, yellow_low=2.0)
    with pytest.raises(ValueError, match="must be finite"):
        Limits(red_high=float("inf"))
