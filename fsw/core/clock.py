"""Clocks: the only source of time for flight code (DESIGN.md, Time).

Every time is an integer number of nanoseconds, so simulated runs are exact and
reproducible bit for bit. A clock answers three questions:

* ``now_ns()`` — the current time [ns] on the clock's own time line (monotonic since an
  arbitrary origin in flight; scene time in SITL).
* ``sleep_until(t_ns)`` — block until ``now_ns() >= t_ns`` (the scheduler calls it
  between frames).
* ``begin_ns()`` / ``end_ns(t0, task)`` — measure one task activation: ``t0 = begin_ns()``
  before the task runs, ``end_ns(t0, task)`` after it, giving the execution time [ns].
  The monotonic clock measures it with ``time.perf_counter_ns``; the simulated clock
  takes it from a cost model, so execution times (and therefore overruns) are
  deterministic in SITL.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol, runtime_checkable

#: A cost model for the simulated clock: task name -> execution time [ns] of one activation.
CostModel = Callable[[str], int]


@runtime_checkable
class Clock(Protocol):
    """What the scheduler and every flight component need from a clock."""

    def now_ns(self) -> int:
        """Current time [ns]."""
        ...

    def sleep_until(self, t_ns: int) -> None:
        """Return once ``now_ns() >= t_ns`` (immediately if already past)."""
        ...

    def begin_ns(self) -> int:
        """Start mark of one task activation (opaque token, ns)."""
        ...

    def end_ns(self, t0: int, task: str) -> int:
        """Execution time [ns] of the activation of ``task`` started at token ``t0``."""
        ...


class MonotonicClock:
    """Wall clock for flight and HIL: ``time.monotonic_ns`` with a low-jitter sleep.

    ``sleep_until`` sleeps with ``time.sleep`` until ``spin_ns`` before the deadline and
    then spins on ``time.monotonic_ns`` for the rest, trading a little CPU (at most
    ``spin_ns`` per frame) for frame starts that do not inherit the OS sleep overshoot.

    Args:
        spin_ns: how long before a deadline to stop sleeping and start spinning [ns].
    """

    __slots__ = ("begin_ns", "spin_ns")

    def __init__(self, spin_ns: int = 1_000_000) -> None:
        if spin_ns < 0:
            raise ValueError(f"spin_ns = {spin_ns!r}: expected >= 0 ns")
        self.spin_ns = int(spin_ns)
        #: perf_counter_ns itself (a C function: no Python call per activation).
        self.begin_ns: Callable[[], int] = time.perf_counter_ns

    def now_ns(self) -> int:
        return time.monotonic_ns()

    def sleep_until(self, t_ns: int) -> None:
        remaining = t_ns - time.monotonic_ns()
        if remaining > self.spin_ns:
            time.sleep((remaining - self.spin_ns) * 1e-9)
        now = time.monotonic_ns
        while now() < t_ns:
            pass

    def end_ns(self, t0: int, task: str) -> int:
        return time.perf_counter_ns() - t0


class SimulatedClock:
    """Clock advanced from outside (SITL): time moves only when told to.

    The runner calls ``advance_to(t_ns)`` (or ``advance(dt_ns)``) in lock-step with the
    plant. ``sleep_until`` jumps straight to the deadline, so ``Scheduler.run`` works on it
    too (faster than real time).

    Execution time of a task activation comes from ``cost_model(task_name) -> ns``
    (default: every activation costs 0 ns). With a cost model the clock also moves forward
    by that cost, as a real CPU would, so overloaded frames really do slip.

    Args:
        t0_ns: initial time [ns].
        cost_model: execution time of one activation of the named task [ns], >= 0.
    """

    __slots__ = ("_cost", "_t")

    def __init__(self, t0_ns: int = 0, cost_model: CostModel | None = None) -> None:
        if not isinstance(t0_ns, int) or isinstance(t0_ns, bool):
            raise ValueError(f"t0_ns = {t0_ns!r}: expected an integer number of nanoseconds")
        self._t = t0_ns
        self._cost = cost_model

    def now_ns(self) -> int:
        return self._t

    def advance_to(self, t_ns: int) -> None:
        """Set the time to ``t_ns`` [ns]; time never goes backwards."""
        if not isinstance(t_ns, int) or isinstance(t_ns, bool):
            raise ValueError(f"t_ns = {t_ns!r}: expected an integer number of nanoseconds")
        if t_ns < self._t:
            raise ValueError(
                f"t_ns = {t_ns} is before the current time {self._t} ns: time never goes back"
            )
        self._t = t_ns

    def advance(self, dt_ns: int) -> None:
        """Move time forward by ``dt_ns`` >= 0 [ns]."""
        if not isinstance(dt_ns, int) or isinstance(dt_ns, bool) or dt_ns < 0:
            raise ValueError(f"dt_ns = {dt_ns!r}: expected an integer >= 0 ns")
        self._t += dt_ns

    def sleep_until(self, t_ns: int) -> None:
        if t_ns > self._t:
            self._t = t_ns

    @property
    def costs_nothing(self) -> bool:
        """True without a cost model: every activation takes 0 ns (``end_ns`` gives 0 and
        moves nothing), so a scheduler may skip the begin/end marks altogether."""
        return self._cost is None

    def begin_ns(self) -> int:
        return self._t

    def end_ns(self, t0: int, task: str) -> int:
        if self._cost is None:
            return 0
        cost = self._cost(task)
        if cost < 0:
            raise ValueError(f"cost model gave {cost!r} ns for task {task!r}: expected >= 0")
        self._t += cost
        return cost
