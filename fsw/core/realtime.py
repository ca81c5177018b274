"""Real-time scheduling for the flight process (Linux ``SCHED_FIFO``).

On the flight computer the flight main runs the scheduler at a real-time priority so that
a frame starts when its deadline comes, not when the kernel gets round to it: under CPU
contention a normal (``SCHED_OTHER``) process can wake milliseconds late, a ``SCHED_FIFO``
one within tens of microseconds (measured in benchmarks/scheduler.md). This needs
``CAP_SYS_NICE`` (or root); without it the request is refused with the reason and the
process keeps its normal policy — never a crash.
"""

from __future__ import annotations

import os
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class RealtimeState:
    """Outcome of a request: ``ok`` and why (or what was set)."""

    ok: bool
    reason: str


def enter_realtime(priority: int = 50) -> RealtimeState:
    """Switch the calling process to ``SCHED_FIFO`` at ``priority`` (1..99)."""
    if not 1 <= priority <= 99:
        raise ValueError(f"priority = {priority!r}: expected 1..99 (SCHED_FIFO)")
    if not hasattr(os, "sched_setscheduler"):
        return RealtimeState(False, "this platform has no sched_setscheduler")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError as error:
        return RealtimeState(False, f"SCHED_FIFO refused (needs CAP_SYS_NICE): {error}")
    except OSError as error:
        return RealtimeState(False, f"SCHED_FIFO failed: {error}")
    return RealtimeState(True, f"SCHED_FIFO priority {priority}")


def leave_realtime() -> RealtimeState:
    """Back to the normal time-sharing policy (``SCHED_OTHER``)."""
    if not hasattr(os, "sched_setscheduler"):
        return RealtimeState(False, "this platform has no sched_setscheduler")
    try:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except OSError as error:
        return RealtimeState(False, f"SCHED_OTHER failed: {error}")
    return RealtimeState(True, "SCHED_OTHER")
