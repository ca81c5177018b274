"""Software bus: typed topics, bounded queues, overflow counters, payloads by reference."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fsw.core.bus import Bus, Overflow


def test_numpy_payload_is_delivered_by_reference() -> None:
    """Every subscriber receives the very array object published (no copy: `is`)."""
    bus = Bus()
    topic = bus.topic("imu", np.ndarray)
    a, b = bus.subscribe(topic), bus.subscribe(topic, depth=2)
    x = np.arange(6.0)
    assert bus.publish(topic, x) == 2
    got_a, got_b = a.pop(), b.pop()
    assert got_a is x and got_b is x
    assert a.pop() is None


@given(
    depth=st.integers(1, 16),
    n=st.integers(0, 60),
    policy=st.sampled_from(list(Overflow)),
)
def test_overflow_policy_and_counters(depth: int, n: int, policy: Overflow) -> None:
    """Publishing n messages into a queue of `depth`: drop-oldest keeps the newest `depth`,
    drop-newest keeps the first `depth`; drops = max(0, n - depth), counted on both the
    subscription and the bus (arithmetic reference)."""
    bus = Bus()
    topic = bus.topic("t", int)
    sub = bus.subscribe(topic, depth=depth, policy=policy)
    for i in range(n):
        bus.publish(topic, i)
    kept = sub.drain()
    drops = max(0, n - depth)
    if policy is Overflow.DROP_OLDEST:
        assert kept == list(range(n))[-depth:] if n else kept == []
        assert sub.dropped_oldest == drops and sub.dropped_newest == 0
    else:
        assert kept == list(range(min(n, depth)))
        assert sub.dropped_newest == drops and sub.dropped_oldest == 0
    assert bus.dropped == drops and bus.published == n
    assert len(sub) == 0


def test_type_and_declaration_errors_change_nothing() -> None:
    """A wrong payload type, an undeclared topic or bad queue settings are refused clearly."""
    bus = Bus()
    topic = bus.topic("t", float)
    sub = bus.subscribe(topic)
    with pytest.raises(ValueError, match="payload str is not a float"):
        bus.publish(topic, "1.0")  # type: ignore[arg-type]
    assert len(sub) == 0 and bus.published == 0
    with pytest.raises(ValueError, match="declared with payload float, not int"):
        bus.topic("t", int)
    assert bus.topic("t", float) is topic
    with pytest.raises(ValueError, match="depth = 0"):
        bus.subscribe(topic, depth=0)
    with pytest.raises(ValueError, match="policy = 'drop_all'"):
        bus.subscribe(topic, policy="drop_all")
    other = Bus().topic("t", float)
    with pytest.raises(ValueError, match="not declared on this bus"):
        bus.publish(other, 1.0)
