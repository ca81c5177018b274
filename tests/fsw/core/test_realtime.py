"""Real-time request: applied when permitted, refused with the reason otherwise."""

from __future__ import annotations

import os

import pytest

from fsw.core import realtime


def test_refusal_is_reported_not_raised(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without CAP_SYS_NICE the kernel says EPERM: the state says so, nothing raises."""

    def refuse(*args: object) -> None:
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    state = realtime.enter_realtime(50)
    assert not state.ok and "needs CAP_SYS_NICE" in state.reason
    with pytest.raises(ValueError, match="priority = 0"):
        realtime.enter_realtime(0)


@pytest.mark.skipif(not hasattr(os, "sched_getscheduler"), reason="Linux only")
def test_enter_and_leave_change_the_policy() -> None:
    """When permitted, the kernel reports SCHED_FIFO after enter and SCHED_OTHER after leave
    (os.sched_getscheduler is the reference)."""
    state = realtime.enter_realtime(10)
    try:
        if state.ok:
            assert os.sched_getscheduler(0) == os.SCHED_FIFO
    finally:
        realtime.leave_realtime()
    assert os.sched_getscheduler(0) == os.SCHED_OTHER
