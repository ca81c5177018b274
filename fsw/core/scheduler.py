"""Time-triggered cooperative scheduler: minor frames, rate groups, contained tasks.

Time line
    Frame ``k`` (k = 0, 1, …) nominally starts at ``epoch + k * period`` where
    ``period = 1 / base_rate_hz`` (a whole number of nanoseconds) and ``epoch`` is the
    clock time when the scheduler started. A rate group at ``rate_hz`` (which must divide
    the base rate) runs in every ``d = base_rate_hz / rate_hz``-th frame: frames with
    ``(k - offset_frames) % d == 0``.

Order within a frame (fixed, documented, tested)
    Tasks run in ascending ``(-group rate_hz, priority, registration order)``: faster
    groups first, then lower ``priority`` values first, then the order of ``add_task``.
    The per-frame dispatch lists for one major frame (LCM of the group divisors) are
    precomputed tuples; dispatch builds no list, dict or tuple per activation (a slip
    frame, which merges groups, is the one exception).

Tasks
    * a plain callable ``step() -> None``, called once per activation;
    * a generator function ``task() -> Generator``: each ``yield`` is a wait request —
      ``None`` or :data:`NEXT` (next activation), :class:`Frames` (n activations later),
      :class:`Timeout` (first activation at or after a delay), :class:`Message` (first
      activation at which a bus subscription has a message, optionally with a timeout).
      The value sent back into the generator is the message, or :data:`TIMEOUT`.
    Waits are checked only at the task's own activations (time-triggered: a message
    published in a frame wakes its waiter at the waiter's next slot, never mid-frame);
    delays are measured on nominal frame times, so they are exact and deterministic.

Measurement
    Every activation is timed with the clock (``begin_ns`` / ``end_ns``): perf_counter in
    flight, a cost model in SITL. A time above the task's budget is an *overrun*:
    counted per task and in total, and raised as a ``TASK_OVERRUN`` event.

Frame slips
    ``run_frame`` runs the frame that is due *now*. If frames were missed (the previous
    frame ran long, or the process was descheduled), they are **skipped, not caught
    up**: the count goes to ``skipped_frames``, a ``FRAME_SLIP`` event is raised, and the
    schedule realigns to the current frame boundary. A rate group whose slot fell in the
    skipped frames runs (once) in the realigned frame, so a slow group is never starved
    by slips; no group ever runs twice in one frame.

Faults
    An exception from a task is contained: the task is marked faulted (``TASK_FAULT``
    event), the rest of the frame runs. Its restart policy (``"never"``, ``"always"`` or
    an integer N = up to N restarts) decides whether it runs again from its next
    activation (a generator task is recreated from its function).

Two ways to drive it, same code: ``run_frame()`` (SITL: the runner advances a
:class:`~fsw.core.clock.SimulatedClock` to ``next_frame_ns`` and calls it in lock-step)
and ``run(until_ns=…, frames=…)`` (flight: sleeps on the clock until each frame).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Generator
from dataclasses import dataclass
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from fsw.core.bus import Subscription
from fsw.core.clock import Clock
from fsw.core.commands import Arg, CommandArgs, CommandError, NoArgs, command
from fsw.core.component import Component, Services
from fsw.core.events import EventSpec, Severity
from fsw.core.telemetry import TelemetrySpec, TlmType

# ------------------------------------------------------------------ configuration


class RateGroupConfig(BaseModel):
    """One rate group: a name, its rate [Hz] (must divide the base rate), a frame offset."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(min_length=1, max_length=32)
    rate_hz: float = Field(gt=0, allow_inf_nan=False)
    #: which frame of its period the group runs in (0 <= offset < base/rate), to spread load
    offset_frames: int = Field(default=0, ge=0)


class SchedulerConfig(BaseModel):
    """Base (minor-frame) rate and the rate groups derived from it."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    base_rate_hz: float = Field(default=50.0, gt=0, le=10_000, allow_inf_nan=False)
    groups: tuple[RateGroupConfig, ...] = Field(
        default=(
            RateGroupConfig(name="fast", rate_hz=50.0),
            RateGroupConfig(name="medium", rate_hz=10.0),
            RateGroupConfig(name="slow", rate_hz=1.0),
        ),
        min_length=1,
    )
    #: telemetry housekeeping interval [frames]; None = one second's worth of frames
    housekeeping_frames: int | None = Field(default=None, ge=1)

    @model_validator(mode="after")
    def _check(self) -> SchedulerConfig:
        period = 1e9 / self.base_rate_hz
        if abs(period - round(period)) > 1e-6:
            raise ValueError(
                f"base_rate_hz = {self.base_rate_hz:g} gives a frame period of {period:.3f} ns: "
                "choose a rate whose period is a whole number of nanoseconds (e.g. 50, 100, 200)"
            )
        names = set()
        for i, g in enumerate(self.groups):
            if g.name in names:
                raise ValueError(f"groups[{i}].name = {g.name!r}: group names must be unique")
            names.add(g.name)
            ratio = self.base_rate_hz / g.rate_hz
            if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9:
                raise ValueError(
                    f"groups[{i}] '{g.name}': rate_hz = {g.rate_hz:g} does not divide "
                    f"base_rate_hz = {self.base_rate_hz:g} (base/rate = {ratio:.6g}, "
                    "expected a whole number >= 1)"
                )
            if g.offset_frames >= round(ratio):
                raise ValueError(
                    f"groups[{i}] '{g.name}': offset_frames = {g.offset_frames} must be below "
                    f"base/rate = {round(ratio)}"
                )
        return self

    @property
    def period_ns(self) -> int:
        return round(1e9 / self.base_rate_hz)


RestartPolicy = Literal["never", "always"] | int


class TaskConfig(BaseModel):
    """Validated registration of one task."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(min_length=1, max_length=64)
    group: str
    priority: int = Field(default=0, ge=-1000, le=1000)
    #: execution-time budget per activation [ns]; None = one base frame period
    budget_ns: int | None = Field(default=None, gt=0)
    restart: Literal["never", "always"] | int = "never"
    #: the watchdog is kicked only while every critical task keeps running
    critical: bool = False

    @model_validator(mode="after")
    def _check(self) -> TaskConfig:
        if isinstance(self.restart, int) and (isinstance(self.restart, bool) or self.restart < 0):
            raise ValueError(
                f"task '{self.name}': restart = {self.restart!r}, expected 'never', 'always' "
                "or a number of restarts >= 0"
            )
        return self


# ------------------------------------------------------------------ wait requests


class _Next:
    __slots__ = ()

    def __repr__(self) -> str:
        return "NEXT"


class _TimeoutMark:
    __slots__ = ()

    def __repr__(self) -> str:
        return "TIMEOUT"


#: yield this (or None) to wait for the task's next activation
NEXT = _Next()
#: sent into a generator whose wait timed out
TIMEOUT = _TimeoutMark()


@dataclass(frozen=True, slots=True)
class Frames:
    """Resume ``n`` >= 1 activations later (``Frames(1)`` is the next activation)."""

    n: int

    def __post_init__(self) -> None:
        if not isinstance(self.n, int) or isinstance(self.n, bool) or self.n < 1:
            raise ValueError(f"Frames(n = {self.n!r}): expected an integer >= 1")


@dataclass(frozen=True, slots=True)
class Timeout:
    """Resume at the first activation whose nominal time is >= now + ``timeout_ns``."""

    timeout_ns: int

    def __post_init__(self) -> None:
        t = self.timeout_ns
        if not isinstance(t, int) or isinstance(t, bool) or t < 0:
            raise ValueError(f"Timeout(timeout_ns = {t!r}): expected an integer >= 0 ns")


@dataclass(frozen=True, slots=True)
class Message:
    """Resume when ``sub`` has a message (sent in), or after ``timeout_ns`` (TIMEOUT sent)."""

    sub: Subscription[Any]
    timeout_ns: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.sub, Subscription):
            raise ValueError(f"Message(sub = {self.sub!r}): expected a bus Subscription")
        t = self.timeout_ns
        if t is not None and (not isinstance(t, int) or isinstance(t, bool) or t < 0):
            raise ValueError(f"Message(timeout_ns = {t!r}): expected None or an integer >= 0 ns")


# task states (ints: the hot loop tests ``if task.state``)
ACTIVE, FAULTED, DISABLED, DONE = 0, 1, 2, 3
STATE_NAMES = {ACTIVE: "active", FAULTED: "faulted", DISABLED: "disabled", DONE: "done"}
# wait kinds of generator tasks
_W_NEXT, _W_FRAMES, _W_MSG, _W_TIME = 0, 1, 2, 3


class Task:
    """One registered task and its statistics (read them; the scheduler writes them)."""

    __slots__ = (
        "activations",
        "budget_ns",
        "critical",
        "factory",
        "faults",
        "fn",
        "gen",
        "group",
        "group_index",
        "is_generator",
        "last_ns",
        "max_ns",
        "name",
        "order",
        "overruns",
        "priority",
        "rate_hz",
        "restart",
        "restart_limit",
        "restarts",
        "state",
        "total_ns",
        "wait_count",
        "wait_deadline",
        "wait_kind",
        "wait_sub",
    )

    def __init__(
        self,
        config: TaskConfig,
        fn: Callable[..., Any],
        group_index: int,
        rate_hz: float,
        order: int,
        budget_ns: int,
    ) -> None:
        self.name = config.name
        self.group = config.group
        self.group_index = group_index
        self.rate_hz = rate_hz
        self.priority = config.priority
        self.order = order
        self.budget_ns = budget_ns
        self.critical = config.critical
        self.restart = config.restart
        #: restarts allowed: -1 = always, 0 = never, N
        self.restart_limit: int = (
            0
            if config.restart == "never"
            else -1
            if config.restart == "always"
            else int(config.restart)
        )
        self.is_generator = inspect.isgeneratorfunction(fn)
        self.factory = fn
        self.fn: Callable[[], Any] | None = None if self.is_generator else fn
        self.gen: Generator[Any, Any, Any] | None = None
        self.state = ACTIVE
        self.activations = 0
        self.overruns = 0
        self.faults = 0
        self.restarts = 0
        self.total_ns = 0
        self.max_ns = 0
        self.last_ns = 0
        self.wait_kind = _W_NEXT
        self.wait_count = 0
        self.wait_deadline: int | None = None
        self.wait_sub: Subscription[Any] | None = None

    @property
    def sort_key(self) -> tuple[float, int, int]:
        return (-self.rate_hz, self.priority, self.order)

    def stats(self) -> dict[str, Any]:
        """Plain-data statistics of this task (telemetry, tests, the CLI)."""
        return {
            "name": self.name,
            "group": self.group,
            "state": STATE_NAMES[self.state],
            "activations": self.activations,
            "overruns": self.overruns,
            "faults": self.faults,
            "restarts": self.restarts,
            "budget_s": self.budget_ns * 1e-9,
            "last_exec_s": self.last_ns * 1e-9,
            "max_exec_s": self.max_ns * 1e-9,
            "mean_exec_s": (self.total_ns / self.activations * 1e-9) if self.activations else 0.0,
        }


# ------------------------------------------------------------------ commands


class TaskArgs(CommandArgs):
    task: str = Arg(description="task name", units="")


class Scheduler(Component):
    """The time-triggered scheduler of one flight instance (see module docstring)."""

    NAME = "scheduler"
    ID = 0x01
    DESCRIPTION = "time-triggered cooperative scheduler: frames, rate groups, task health"

    TASK_OVERRUN = EventSpec(
        1,
        Severity.WARNING,
        "task {task} ran {elapsed_us:.1f} us, budget {budget_us:.1f} us (overrun {count})",
        "an activation took longer than its budget",
    )
    FRAME_SLIP = EventSpec(
        2,
        Severity.WARNING,
        "frame {frame} started {late_us:.1f} us late: {skipped} frame(s) skipped, realigned",
        "one or more frames were missed and skipped (no catch-up)",
    )
    TASK_FAULT = EventSpec(3, Severity.ERROR, "task {task} raised {error}", "a task raised")
    TASK_RESTARTED = EventSpec(
        4, Severity.INFO, "task {task} restarted (restart {restarts}, policy {policy})"
    )
    TASK_STOPPED = EventSpec(
        5, Severity.ERROR, "task {task} stopped after a fault (restart policy {policy})"
    )
    TASK_FINISHED = EventSpec(6, Severity.INFO, "generator task {task} returned")
    TASK_ENABLED = EventSpec(7, Severity.INFO, "task {task} enabled by command")
    TASK_DISABLED = EventSpec(8, Severity.INFO, "task {task} disabled by command")

    FRAME_COUNT = TelemetrySpec(1, TlmType.U64, "", "frames run since start")
    SKIPPED_FRAMES = TelemetrySpec(2, TlmType.U64, "", "frames skipped by slips")
    SLIPS = TelemetrySpec(3, TlmType.U64, "", "frame slips (late by one frame or more)")
    OVERRUNS = TelemetrySpec(4, TlmType.U64, "", "task overruns, all tasks")
    FAULTS = TelemetrySpec(5, TlmType.U64, "", "task faults, all tasks")
    LATE_MAX = TelemetrySpec(
        6, TlmType.F64, "s", "largest frame-start lateness in the last housekeeping interval"
    )
    TASKS = TelemetrySpec(
        7,
        TlmType.RECORD,
        "",
        "per task: name, group, state, activations, overruns, faults, restarts, "
        "budget_s, last_exec_s, max_exec_s, mean_exec_s",
    )

    def __init__(
        self,
        config: SchedulerConfig | None = None,
        clock: Clock | None = None,
        services: Services | None = None,
    ) -> None:
        if services is None:
            services = Services.create(clock)
        elif clock is not None and clock is not services.clock:
            raise ValueError("scheduler: clock must be the services' clock")
        super().__init__(services)
        self.config = config or SchedulerConfig()
        self.period_ns = self.config.period_ns
        self._group_index = {g.name: i for i, g in enumerate(self.config.groups)}
        self._divisors = [round(self.config.base_rate_hz / g.rate_hz) for g in self.config.groups]
        self._offsets = [g.offset_frames for g in self.config.groups]
        self.major_frames = math.lcm(*self._divisors)
        self._hk_frames = self.config.housekeeping_frames or max(1, round(self.config.base_rate_hz))
        self.tasks: dict[str, Task] = {}
        self._table: tuple[tuple[Task, ...], ...] = ((),) * self.major_frames
        self._begin = self.clock.begin_ns
        self._end = self.clock.end_ns
        #: activations cost nothing on this clock (a ``SimulatedClock`` without a cost
        #: model, which cannot gain one): ``_dispatch_free`` skips the marks
        self._free = bool(getattr(self.clock, "costs_nothing", False))
        self.epoch_ns: int | None = None
        self._next_frame = 0
        #: the frame being (or last) run: index, nominal start [ns], lateness [ns]
        self.frame_index = -1
        self.frame_t_ns = 0
        self.late_ns = 0
        self._late_max_ns = 0
        self.frames_run = 0
        self.skipped_frames = 0
        self.slips = 0
        self.overruns = 0
        self.faults = 0
        self._stop = False

    # -------------------------------------------------------------- registration
    def add_task(
        self,
        name: str,
        fn: Callable[..., Any],
        group: str,
        *,
        priority: int = 0,
        budget_ns: int | None = None,
        restart: RestartPolicy = "never",
        critical: bool = False,
    ) -> Task:
        """Register a task in a rate group (see module docstring for the order)."""
        config = TaskConfig(
            name=name,
            group=group,
            priority=priority,
            budget_ns=budget_ns,
            restart=restart,
            critical=critical,
        )
        if config.name in self.tasks:
            raise ValueError(f"task name {config.name!r} is already registered")
        if config.group not in self._group_index:
            raise ValueError(
                f"task '{config.name}': group = {config.group!r}, expected one of "
                f"{list(self._group_index)}"
            )
        if not callable(fn):
            raise ValueError(f"task '{config.name}': fn = {fn!r} is not callable")
        gi = self._group_index[config.group]
        task = Task(
            config,
            fn,
            gi,
            self.config.groups[gi].rate_hz,
            len(self.tasks),
            config.budget_ns or self.period_ns,
        )
        if task.is_generator:
            task.gen = fn()
        self.tasks[config.name] = task
        self._rebuild()
        return task

    def _slot(self, group_index: int, frame: int) -> bool:
        return (frame - self._offsets[group_index]) % self._divisors[group_index] == 0

    def _rebuild(self) -> None:
        ordered = sorted(self.tasks.values(), key=lambda t: t.sort_key)
        self._table = tuple(
            tuple(t for t in ordered if self._slot(t.group_index, f))
            for f in range(self.major_frames)
        )

    def dispatch_list(self, frame: int) -> tuple[Task, ...]:
        """The tasks of frame ``frame`` in run order (the precomputed table)."""
        return self._table[frame % self.major_frames]

    # -------------------------------------------------------------- running
    @property
    def next_frame_ns(self) -> int:
        """Nominal start [ns] of the next frame to run (starts the epoch if not started)."""
        if self.epoch_ns is None:
            self.start()
        return self.epoch_ns + self._next_frame * self.period_ns  # type: ignore[operator]

    def start(self, epoch_ns: int | None = None) -> None:
        """Fix frame 0's start time (default: now). Called implicitly by the first frame."""
        self.epoch_ns = self.clock.now_ns() if epoch_ns is None else int(epoch_ns)

    def stop(self) -> None:
        """Make ``run`` return after the current frame (callable from a task)."""
        self._stop = True

    def run(self, until_ns: int | None = None, frames: int | None = None) -> int:
        """Run frames on the clock until a frame would start at or after ``until_ns``,
        ``frames`` frames have run, or ``stop()`` is called; returns the frames run."""
        if until_ns is None and frames is None:
            raise ValueError("run: give until_ns or frames (or call stop() from a task)")
        self._stop = False
        n = 0
        sleep_until = self.clock.sleep_until
        while not self._stop and (frames is None or n < frames):
            t_next = self.next_frame_ns
            if until_ns is not None and t_next >= until_ns:
                break
            sleep_until(t_next)
            self.run_frame()
            n += 1
        return n

    def run_frame(self) -> int:
        """Run the frame that is due now (see module docstring); returns its index.

        Called before the next frame's nominal start (lock-step without advancing the
        clock), it runs the next frame anyway; ``late_ns`` is then negative.
        """
        now = self.clock.now_ns()
        epoch = self.epoch_ns
        if epoch is None:
            self.start()
            epoch = self.epoch_ns
        k = self._next_frame
        period = self.period_ns
        due = (now - epoch) // period  # type: ignore[operator]
        if due > k:
            tasks = self._merged(k, due)
            skipped = due - k
            self.skipped_frames += skipped
            self.slips += 1
            k = due
        else:
            tasks = self._table[k % self.major_frames]
            skipped = 0
        nominal = epoch + k * period  # type: ignore[operator]
        self.frame_index = k
        self.frame_t_ns = nominal
        late = now - nominal
        self.late_ns = late
        if late > self._late_max_ns:
            self._late_max_ns = late
        if skipped:
            self.emit(self.FRAME_SLIP, frame=k, late_us=late / 1e3, skipped=skipped)
        return self._finish_frame(k, tasks)

    def _finish_frame(self, k: int, tasks: tuple[Task, ...]) -> int:
        """Dispatch frame k's tasks and do its bookkeeping (``run_frame``'s tail)."""
        if tasks:  # a frame with no task due (most frames of slow groups) dispatches nothing
            self._dispatch(tasks)
        k1 = self._next_frame = k + 1
        self.frames_run += 1
        if k1 % self._hk_frames == 0:
            self.housekeeping()
        return k

    def run_next_frame(self) -> int:
        """Lock-step on a :class:`SimulatedClock`: ``clock.advance_to(next_frame_ns)`` if
        the clock is behind it, then ``run_frame()`` — the same calls, task order and
        bookkeeping; returns the frame index.

        When the clock then reads exactly the frame's nominal start (the lock-step case)
        the frame is due with no slip and no lateness, so its bookkeeping is written at
        once; otherwise this is ``run_frame()``."""
        if self.epoch_ns is None:
            self.start()
        k = self._next_frame
        t = self.epoch_ns + k * self.period_ns  # type: ignore[operator]
        clock = self.clock
        if t > clock.now_ns():
            clock.advance_to(t)  # type: ignore[attr-defined]
        if clock.now_ns() != t:
            return self.run_frame()
        # ``run_frame`` with now == nominal start of frame k: due == k (no slip), late 0
        # (``_late_max_ns`` >= 0 always), no FRAME_SLIP
        self.frame_index = k
        self.frame_t_ns = t
        self.late_ns = 0
        return self._finish_frame(k, self._table[k % self.major_frames])

    def _merged(self, first: int, due: int) -> tuple[Task, ...]:
        """Tasks of every group with a slot in frames first..due, each group once, in order."""
        span = due - first + 1
        groups = {
            gi
            for gi in range(len(self._divisors))
            if span >= self._divisors[gi] or any(self._slot(gi, f) for f in range(first, due + 1))
        }
        ordered = sorted(self.tasks.values(), key=lambda t: t.sort_key)
        return tuple(t for t in ordered if t.group_index in groups)

    def _dispatch(self, tasks: tuple[Task, ...]) -> None:
        if self._free:
            self._dispatch_free(tasks)
            return
        begin = self._begin
        end = self._end
        for task in tasks:
            if task.state:
                continue
            if task.fn is not None:
                t0 = begin()
                try:
                    task.fn()
                except Exception as error:
                    end(t0, task.name)
                    self._fault(task, error)
                    continue
                dt = end(t0, task.name)
            else:
                dt = self._resume(task)
                if dt < 0:
                    continue
            task.activations += 1
            task.total_ns += dt
            task.last_ns = dt
            if dt > task.max_ns:
                task.max_ns = dt
            if dt > task.budget_ns:
                self._overrun(task, dt)

    def _dispatch_free(self, tasks: tuple[Task, ...]) -> None:
        """``_dispatch`` on a clock whose activations cost nothing (``SimulatedClock``
        without a cost model): the begin/end marks would give 0 ns and change nothing, so
        they are not taken; the task statistics get the same 0 ns: a plain task's
        activation adds 0 to ``total_ns``, leaves ``last_ns`` at the 0 every activation on
        this clock gave, is no new maximum (``max_ns`` >= 0) and no overrun (budgets > 0),
        so only its count moves."""
        for task in tasks:
            if task.state:
                continue
            fn = task.fn
            if fn is not None:
                try:
                    fn()
                except Exception as error:
                    self._fault(task, error)
                    continue
                task.activations += 1
                continue
            dt = self._resume(task)
            if dt < 0:
                continue
            task.activations += 1
            task.total_ns += dt
            task.last_ns = dt
            if dt > task.max_ns:
                task.max_ns = dt
            if dt > task.budget_ns:
                self._overrun(task, dt)

    def _resume(self, task: Task) -> int:
        """One activation of a generator task: -1 if it is still waiting or faulted."""
        kind = task.wait_kind
        value: Any = None
        if kind == _W_FRAMES:
            task.wait_count -= 1
            if task.wait_count > 0:
                return -1
        elif kind == _W_MSG:
            value = task.wait_sub.pop()  # type: ignore[union-attr]
            if value is None:
                if task.wait_deadline is None or self.frame_t_ns < task.wait_deadline:
                    return -1
                value = TIMEOUT
        elif kind == _W_TIME:
            if self.frame_t_ns < task.wait_deadline:  # type: ignore[operator]
                return -1
            value = TIMEOUT
        t0 = self._begin()
        try:
            request = task.gen.send(value)  # type: ignore[union-attr]
        except StopIteration:
            dt = self._end(t0, task.name)
            task.state = DONE
            self.emit(self.TASK_FINISHED, task=task.name)
            return dt
        except Exception as error:
            self._end(t0, task.name)
            self._fault(task, error)
            return -1
        dt = self._end(t0, task.name)
        if request is None or request is NEXT:
            task.wait_kind = _W_NEXT
        elif type(request) is Frames:
            task.wait_kind = _W_FRAMES
            task.wait_count = request.n
        elif type(request) is Message:
            task.wait_kind = _W_MSG
            task.wait_sub = request.sub
            task.wait_deadline = (
                None if request.timeout_ns is None else self.frame_t_ns + request.timeout_ns
            )
        elif type(request) is Timeout:
            task.wait_kind = _W_TIME
            task.wait_deadline = self.frame_t_ns + request.timeout_ns
        else:
            self._fault(
                task,
                TypeError(f"yielded {request!r}: expected None, NEXT, Frames, Timeout or Message"),
            )
            return -1
        return dt

    def _overrun(self, task: Task, dt: int) -> None:
        task.overruns += 1
        self.overruns += 1
        self.emit(
            self.TASK_OVERRUN,
            task=task.name,
            elapsed_us=dt / 1e3,
            budget_us=task.budget_ns / 1e3,
            count=task.overruns,
        )

    def _fault(self, task: Task, error: BaseException) -> None:
        task.faults += 1
        self.faults += 1
        self.emit(self.TASK_FAULT, task=task.name, error=f"{type(error).__name__}: {error}")
        limit = task.restart_limit
        if limit < 0 or task.restarts < limit:
            task.restarts += 1
            self._reset(task)
            self.emit(
                self.TASK_RESTARTED, task=task.name, restarts=task.restarts, policy=task.restart
            )
        else:
            task.state = FAULTED
            if task.gen is not None:
                task.gen.close()
            self.emit(self.TASK_STOPPED, task=task.name, policy=task.restart)

    def _reset(self, task: Task) -> None:
        """Fresh start of a task: a new generator, no pending wait, state ACTIVE."""
        task.wait_kind = _W_NEXT
        task.wait_sub = None
        task.wait_deadline = None
        task.state = ACTIVE
        if task.is_generator:
            if task.gen is not None:
                task.gen.close()
            task.gen = task.factory()

    # -------------------------------------------------------------- reporting
    def housekeeping(self) -> None:
        """Write the scheduler's telemetry channels (every housekeeping interval)."""
        self.set_tlm(self.FRAME_COUNT, self.frames_run)
        self.set_tlm(self.SKIPPED_FRAMES, self.skipped_frames)
        self.set_tlm(self.SLIPS, self.slips)
        self.set_tlm(self.OVERRUNS, self.overruns)
        self.set_tlm(self.FAULTS, self.faults)
        self.set_tlm(self.LATE_MAX, self._late_max_ns * 1e-9)
        self.set_tlm(self.TASKS, [t.stats() for t in self.tasks.values()])
        self._late_max_ns = 0

    def task(self, name: str) -> Task:
        try:
            return self.tasks[name]
        except KeyError:
            raise ValueError(f"task {name!r}: no such task (tasks: {list(self.tasks)})") from None

    # -------------------------------------------------------------- commands
    @command(1, TaskArgs)
    def restart_task(self, args: TaskArgs) -> str:
        """Restart a task (faulted, finished or disabled) from its next activation."""
        task = self._task_for_command(args.task)
        task.restarts += 1
        self._reset(task)
        self.emit(self.TASK_RESTARTED, task=task.name, restarts=task.restarts, policy="command")
        return f"task {task.name} restarted"

    @command(2, TaskArgs)
    def enable_task(self, args: TaskArgs) -> str:
        """Enable a task disabled by command."""
        task = self._task_for_command(args.task)
        if task.state != DISABLED:
            raise CommandError(f"task {task.name} is {STATE_NAMES[task.state]}, not disabled")
        task.state = ACTIVE
        self.emit(self.TASK_ENABLED, task=task.name)
        return f"task {task.name} enabled"

    @command(3, TaskArgs)
    def disable_task(self, args: TaskArgs) -> str:
        """Stop dispatching a task until enabled again."""
        task = self._task_for_command(args.task)
        if task.state != ACTIVE:
            raise CommandError(f"task {task.name} is {STATE_NAMES[task.state]}, not active")
        task.state = DISABLED
        self.emit(self.TASK_DISABLED, task=task.name)
        return f"task {task.name} disabled"

    @command(4, NoArgs)
    def reset_counters(self, args: NoArgs) -> str:
        """Zero the slip, overrun and fault counters (scheduler and every task)."""
        self.skipped_frames = self.slips = self.overruns = self.faults = 0
        for t in self.tasks.values():
            t.overruns = t.faults = t.max_ns = 0
        return "counters reset"

    def _task_for_command(self, name: str) -> Task:
        if name not in self.tasks:
            raise CommandError(f"task {name!r}: no such task (tasks: {', '.join(self.tasks)})")
        return self.tasks[name]
