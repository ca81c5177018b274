"""Clocks: simulated time is exact and monotone; the wall clock sleeps until a deadline."""

from __future__ import annotations

import time

import pytest

from fsw.core.clock import Clock, MonotonicClock, SimulatedClock


def test_both_clocks_satisfy_the_protocol() -> None:
    """The scheduler only needs the Clock protocol (structural check)."""
    assert isinstance(MonotonicClock(), Clock)
    assert isinstance(SimulatedClock(), Clock)


def test_simulated_clock_moves_only_forward_in_integer_ns() -> None:
    """Time never goes back; non-integer times are refused with the value in the message."""
    c = SimulatedClock(5)
    c.advance_to(10)
    c.advance(7)
    assert c.now_ns() == 17
    with pytest.raises(ValueError, match="t_ns = 16 is before the current time 17"):
        c.advance_to(16)
    with pytest.raises(ValueError, match=r"t_ns = 1\.5"):
        c.advance_to(1.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="dt_ns = -1"):
        c.advance(-1)
    c.sleep_until(3)  # in the past: no-op
    assert c.now_ns() == 17


def test_simulated_cost_model_measures_and_consumes_time() -> None:
    """An activation's execution time is the cost model's value and the clock advances by it."""
    c = SimulatedClock(0, cost_model=lambda name: {"a": 300, "b": 0}[name])
    t0 = c.begin_ns()
    assert c.end_ns(t0, "a") == 300
    assert c.now_ns() == 300
    assert c.end_ns(c.begin_ns(), "b") == 0
    bad = SimulatedClock(0, cost_model=lambda name: -1)
    with pytest.raises(ValueError, match="cost model gave -1 ns for task 'x'"):
        bad.end_ns(0, "x")


def test_monotonic_sleep_until_reaches_the_deadline() -> None:
    """sleep_until returns at or after the deadline (monotonic_ns is the reference)."""
    c = MonotonicClock(spin_ns=500_000)
    for delay in (0, 2_000_000, 5_000_000):
        deadline = c.now_ns() + delay
        c.sleep_until(deadline)
        assert time.monotonic_ns() >= deadline
    t0 = c.begin_ns()
    assert c.end_ns(t0, "x") >= 0
    with pytest.raises(ValueError, match="spin_ns = -5"):
        MonotonicClock(spin_ns=-5)
