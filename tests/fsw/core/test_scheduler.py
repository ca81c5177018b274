"""Scheduler: order, rates, overruns, slips, faults, generator waits, reproducibility.

The reference for every check is the documented rule in fsw/core/scheduler.py, recomputed
independently here (slot of group g in frame k: (k - offset) % (base/rate) == 0; order by
(-rate, priority, registration)), with a SimulatedClock whose cost model fixes every
execution time exactly.
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fsw.core.bus import Bus
from fsw.core.clock import MonotonicClock, SimulatedClock
from fsw.core.component import Services
from fsw.core.scheduler import (
    FAULTED,
    NEXT,
    TIMEOUT,
    Frames,
    Message,
    Scheduler,
    SchedulerConfig,
    Timeout,
)

MS = 1_000_000


def _config(base: int, divisors: list[int], offsets: list[int]) -> SchedulerConfig:
    groups = [
        {"name": f"g{i}", "rate_hz": base / d, "offset_frames": o % d}
        for i, (d, o) in enumerate(zip(divisors, offsets, strict=True))
    ]
    return SchedulerConfig(base_rate_hz=base, groups=groups)


@st.composite
def task_sets(draw: Any) -> tuple[SchedulerConfig, list[tuple[int, int]]]:
    base = draw(st.sampled_from([10, 20, 50, 100]))
    divisors = [d for d in range(1, base + 1) if base % d == 0 and d <= 10]
    chosen = draw(st.lists(st.sampled_from(divisors), min_size=1, max_size=4, unique=True))
    offsets = draw(st.lists(st.integers(0, 9), min_size=len(chosen), max_size=len(chosen)))
    tasks = draw(
        st.lists(
            st.tuples(st.integers(0, len(chosen) - 1), st.integers(-3, 3)),
            min_size=1,
            max_size=12,
        )
    )
    return _config(base, chosen, offsets), tasks


def _expected_order(config: SchedulerConfig, tasks: list[tuple[int, int]], frame: int) -> list[str]:
    base = config.base_rate_hz
    rows = []
    for i, (g, prio) in enumerate(tasks):
        grp = config.groups[g]
        d = round(base / grp.rate_hz)
        if (frame - grp.offset_frames) % d == 0:
            rows.append(((-grp.rate_hz, prio, i), f"t{i}"))
    return [name for _, name in sorted(rows)]


@settings(max_examples=40, deadline=None)
@given(task_sets())
def test_order_within_each_frame_is_the_documented_one(
    case: tuple[SchedulerConfig, list[tuple[int, int]]],
) -> None:
    """Every frame runs exactly its groups' tasks, in (-rate, priority, registration) order,
    and two identical schedulers produce the identical sequence."""
    config, tasks = case
    runs = []
    for _ in range(2):
        sched = Scheduler(config, SimulatedClock())
        log: list[tuple[int, str]] = []
        for i, (g, prio) in enumerate(tasks):
            name = f"t{i}"
            sched.add_task(
                name,
                lambda n=name, s=sched, lg=log: lg.append((s.frame_index, n)),
                f"g{g}",
                priority=prio,
            )
        frames = 2 * sched.major_frames + 3
        sched.run(frames=frames)
        by_frame: dict[int, list[str]] = defaultdict(list)
        for k, n in log:
            by_frame[k].append(n)
        for k in range(frames):
            assert by_frame.get(k, []) == _expected_order(config, tasks, k), k
        runs.append(log)
    assert runs[0] == runs[1]


@st.composite
def loaded_task_sets(draw: Any) -> dict[str, Any]:
    config, tasks = draw(task_sets())
    period = config.period_ns
    n = len(tasks)
    budgets = [draw(st.integers(period // 20, period // 2)) for _ in range(n)]
    # per task, a cycle of costs: mostly within budget, sometimes far over (up to 3 frames)
    costs = [
        draw(
            st.lists(
                st.one_of(
                    st.integers(0, budgets[i]),
                    st.integers(budgets[i] + 1, 3 * period),
                ),
                min_size=1,
                max_size=6,
            )
        )
        for i in range(n)
    ]
    return {"config": config, "tasks": tasks, "budgets": budgets, "costs": costs}


@settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(loaded_task_sets())
def test_overruns_exact_slips_realign_and_no_group_is_starved(case: dict[str, Any]) -> None:
    """With costs fixed by a cost model (which also consumes simulated time, so heavy
    frames really slip):
    * an overrun is counted, and a TASK_OVERRUN event raised, exactly for the activations
      whose cost exceeds the budget, in order;
    * frames are never run twice or caught up: executed frame indices strictly increase,
      each group runs at most once per frame, and skipped frames = gaps in the indices;
    * no task is starved: a task runs in frame f exactly when its group has a slot in
      (previous executed frame, f] (a slot skipped by a slip is served in the realigned
      frame)."""
    config, tasks, budgets, costs = case["config"], case["tasks"], case["budgets"], case["costs"]
    calls: dict[str, int] = defaultdict(int)
    activations: list[tuple[int, str]] = []
    sched: Scheduler

    def cost(name: str) -> int:
        i = int(name[1:])
        c = costs[i][calls[name] % len(costs[i])]
        calls[name] += 1
        activations.append((sched.frame_index, name))
        return c

    # an event log large enough to keep every overrun event of the run
    services = Services.create(SimulatedClock(0, cost), event_capacity=1_000_000)
    sched = ProbeScheduler(config, services=services)
    for i, (g, prio) in enumerate(tasks):
        sched.add_task(f"t{i}", lambda: None, f"g{g}", priority=prio, budget_ns=budgets[i])
    sched.run(frames=3 * sched.major_frames + 5)

    frames_seen = [k for k, _ in activations]
    assert frames_seen == sorted(frames_seen)
    # frames are never repeated; the gaps are exactly the skipped frames
    assert sched.executed == sorted(set(sched.executed))
    assert sched.skipped_frames == sched.executed[-1] + 1 - len(sched.executed)
    # overruns: exactly the activations whose cost exceeded the budget
    for i in range(len(tasks)):
        name = f"t{i}"
        n = calls[name]
        over = [j for j in range(n) if costs[i][j % len(costs[i])] > budgets[i]]
        assert sched.tasks[name].overruns == len(over)
        counts = [
            r.args["count"]
            for r in sched.services.events.records()
            if r.name == "TASK_OVERRUN" and r.args["task"] == name
        ]
        assert counts == list(range(1, len(over) + 1))
    # at most once per frame per task, and the starvation-free serving rule
    per_frame: dict[int, list[str]] = defaultdict(list)
    for k, name in activations:
        per_frame[k].append(name)
    for names in per_frame.values():
        assert len(names) == len(set(names))
    assert set(per_frame) <= set(sched.executed)
    prev = -1
    for f in sched.executed:
        expected = set()
        for i, (g, _) in enumerate(tasks):
            grp = config.groups[g]
            d = round(config.base_rate_hz / grp.rate_hz)
            if any((k - grp.offset_frames) % d == 0 for k in range(prev + 1, f + 1)):
                expected.add(f"t{i}")
        assert set(per_frame.get(f, [])) == expected, (f, prev)
        prev = f


class ProbeScheduler(Scheduler):
    """Records the index of every frame it runs (test probe; behaviour unchanged)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.executed: list[int] = []

    def run_frame(self) -> int:
        k = super().run_frame()
        self.executed.append(k)
        return k


def test_late_frame_skips_without_catch_up_and_counts() -> None:
    """Frame 4 (starts at 80 ms) has a task costing 3.5 periods, so it ends at 150 ms,
    inside frame 7's window: frames 5 and 6 are skipped (counted, one FRAME_SLIP event),
    frame 7 runs late and the schedule carries on from there; the 10 Hz group whose slot
    (frame 5) was skipped runs once in frame 7."""
    period = 20 * MS
    cfg = SchedulerConfig(
        base_rate_hz=50,
        groups=[{"name": "fast", "rate_hz": 50}, {"name": "slow", "rate_hz": 10}],
    )
    log: list[tuple[int, str]] = []
    sched: Scheduler

    def cost(name: str) -> int:
        log.append((sched.frame_index, name))
        return round(3.5 * period) if (name == "hog" and sched.frame_index == 4) else 0

    sched = Scheduler(cfg, SimulatedClock(0, cost))
    sched.add_task("hog", lambda: None, "fast", budget_ns=period)
    sched.add_task("slow", lambda: None, "slow")
    sched.run(frames=9)
    frames = [k for k, n in log if n == "hog"]
    assert frames == [0, 1, 2, 3, 4, 7, 8, 9, 10]
    assert sched.skipped_frames == 2 and sched.slips == 1
    assert sorted(k for k, n in log if n == "slow") == [0, 7, 10]  # slot 5 served at 7
    slips = [r for r in sched.services.events.records() if r.name == "FRAME_SLIP"]
    assert len(slips) == 1 and slips[0].args["skipped"] == 2
    assert slips[0].args["late_us"] == 10_000.0
    assert [r.name for r in sched.services.events.records()].count("TASK_OVERRUN") == 1


def test_lock_step_run_frame_follows_the_advanced_clock() -> None:
    """SITL drive: advance the simulated clock to next_frame_ns, call run_frame; frame k
    runs at nominal time k * period; jumping the clock ahead counts skipped frames."""
    clock = SimulatedClock()
    sched = Scheduler(SchedulerConfig(), clock)
    seen: list[tuple[int, int]] = []
    sched.add_task("t", lambda: seen.append((sched.frame_index, clock.now_ns())), "fast")
    for _ in range(3):
        clock.advance_to(sched.next_frame_ns)
        sched.run_frame()
    clock.advance_to(sched.next_frame_ns + 5 * sched.period_ns + 1)
    sched.run_frame()
    assert seen == [(0, 0), (1, 20 * MS), (2, 40 * MS), (8, 160 * MS + 1)]
    assert sched.skipped_frames == 5 and sched.late_ns == 1


def test_raising_task_is_contained_and_restart_policies_hold() -> None:
    """A raising task is faulted with an event; the others keep running every frame;
    'never' stops at the first fault, N allows N restarts, 'always' restarts forever."""
    sched = Scheduler(SchedulerConfig(), SimulatedClock())
    calls: dict[str, int] = defaultdict(int)

    def make(name: str, raise_on: set[int] | None) -> Any:
        def step() -> None:
            calls[name] += 1
            if raise_on is None or calls[name] in raise_on:
                raise RuntimeError(f"{name} boom {calls[name]}")

        return step

    sched.add_task("never", make("never", None), "fast", restart="never")
    sched.add_task("twice", make("twice", {1, 3, 5}), "fast", restart=2)
    sched.add_task("always", make("always", None), "fast", restart="always")
    sched.add_task("good", make("good", set()), "fast")
    sched.run(frames=10)
    t = sched.tasks
    assert calls["good"] == 10 and t["good"].activations == 10
    assert calls["never"] == 1 and t["never"].state == FAULTED and t["never"].faults == 1
    # twice: calls 1 (fault, restart 1), 2 ok, 3 (fault, restart 2), 4 ok, 5 (fault: stop)
    assert calls["twice"] == 5 and t["twice"].restarts == 2 and t["twice"].state == FAULTED
    assert t["twice"].activations == 2
    assert calls["always"] == 10 and t["always"].restarts == 10 and t["always"].state == 0
    names = sched.services.events.names()
    assert names.count("scheduler.TASK_STOPPED") == 2
    fault = next(r for r in sched.services.events.records() if r.name == "TASK_FAULT")
    assert "RuntimeError: never boom 1" in fault.text


def test_generator_waits_frames_timeout_message() -> None:
    """Generator tasks: Frames(n) resumes n activations later, Timeout on nominal frame
    time, Message with the payload or TIMEOUT; a bad yield faults the task with the reason;
    restart recreates the generator from its function."""
    bus = Bus()
    topic = bus.topic("cmd", int)
    sub = bus.subscribe(topic, depth=4)
    sched = Scheduler(SchedulerConfig(), SimulatedClock())
    log: list[tuple[str, int, Any]] = []

    def frames() -> Any:
        while True:
            log.append(("frames", sched.frame_index, None))
            yield Frames(3)

    def timeout() -> Any:
        log.append(("timeout", sched.frame_index, None))
        v = yield Timeout(50 * MS)  # 2.5 frames -> first frame with t >= 50 ms is 3
        log.append(("timeout", sched.frame_index, v))
        yield NEXT
        log.append(("timeout", sched.frame_index, None))

    def message() -> Any:
        while True:
            v = yield Message(sub, timeout_ns=60 * MS)
            log.append(("message", sched.frame_index, v))

    def bad() -> Any:
        yield 42

    sched.add_task("frames", frames, "fast")
    sched.add_task("timeout", timeout, "fast")
    sched.add_task("message", message, "fast")
    sched.add_task("bad", bad, "fast", restart=1)
    sched.add_task("pub", lambda: sched.frame_index == 1 and bus.publish(topic, 7), "fast")
    sched.run(frames=9)
    assert [k for n, k, _ in log if n == "frames"] == [0, 3, 6]
    assert [(k, v) for n, k, v in log if n == "timeout"] == [(0, None), (3, TIMEOUT), (4, None)]
    # published in frame 1 after message ran -> delivered at its next activation (2);
    # then no message: timeout 60 ms after frame 2 (40 ms) -> frame 5, then frame 8
    assert [(k, v) for n, k, v in log if n == "message"] == [(2, 7), (5, TIMEOUT), (8, TIMEOUT)]
    assert sched.tasks["timeout"].state == 3  # DONE after returning
    assert sched.tasks["bad"].state == FAULTED and sched.tasks["bad"].restarts == 1
    fault = next(r for r in sched.services.events.records() if r.name == "TASK_FAULT")
    assert "yielded 42" in fault.text


def test_wait_request_validation() -> None:
    """Wait requests refuse bad values with the value in the message."""
    with pytest.raises(ValueError, match=r"Frames\(n = 0\)"):
        Frames(0)
    with pytest.raises(ValueError, match=r"Timeout\(timeout_ns = -1\)"):
        Timeout(-1)
    with pytest.raises(ValueError, match="expected a bus Subscription"):
        Message("not a sub")  # type: ignore[arg-type]


@settings(max_examples=25, deadline=None)
@given(loaded_task_sets(), st.integers(0, 2**32 - 1))
def test_simulated_runs_are_bit_for_bit_reproducible(case: dict[str, Any], seed: int) -> None:
    """Two runs of the same task set and cost model give identical traces: activations with
    their simulated times, every event (time, id, text) and every telemetry value."""
    import random

    def one_run() -> tuple[Any, ...]:
        rng = random.Random(seed)
        config, tasks = case["config"], case["tasks"]
        trace: list[tuple[int, str, int]] = []
        clock = SimulatedClock(0, lambda name: rng.randrange(0, 2 * config.period_ns // 3))
        sched = Scheduler(config, clock)
        for i, (g, prio) in enumerate(tasks):
            sched.add_task(
                f"t{i}",
                lambda n=f"t{i}": trace.append((sched.frame_index, n, clock.now_ns())),
                f"g{g}",
                priority=prio,
                budget_ns=case["budgets"][i],
            )
        sched.run(frames=2 * sched.major_frames + 60)
        sched.housekeeping()
        events = [(r.t_ns, r.event_id, r.text) for r in sched.services.events.records()]
        return trace, events, repr(sched.services.telemetry.snapshot())

    assert one_run() == one_run()


def test_config_errors_name_the_field_and_value() -> None:
    """Bad configurations are refused with the group, the value and the rule."""
    with pytest.raises(ValueError, match=r"'odd': rate_hz = 7 does not divide base_rate_hz = 50"):
        SchedulerConfig(base_rate_hz=50, groups=[{"name": "odd", "rate_hz": 7}])
    with pytest.raises(ValueError, match="whole number of nanoseconds"):
        SchedulerConfig(base_rate_hz=3, groups=[{"name": "a", "rate_hz": 1}])
    with pytest.raises(ValueError, match="offset_frames = 5 must be below base/rate = 5"):
        SchedulerConfig(base_rate_hz=50, groups=[{"name": "a", "rate_hz": 10, "offset_frames": 5}])
    with pytest.raises(ValueError, match="'fast': rate_hz = 100 does not divide"):
        SchedulerConfig(base_rate_hz=50, groups=[{"name": "fast", "rate_hz": 100}])
    sched = Scheduler(SchedulerConfig(), SimulatedClock())
    with pytest.raises(ValueError, match=r"group = 'warp', expected one of \['fast'"):
        sched.add_task("x", lambda: None, "warp")
    sched.add_task("x", lambda: None, "fast")
    with pytest.raises(ValueError, match="'x' is already registered"):
        sched.add_task("x", lambda: None, "fast")
    with pytest.raises(ValueError, match="restart = -2"):
        sched.add_task("y", lambda: None, "fast", restart=-2)


def test_monotonic_clock_run_keeps_the_frame_rate() -> None:
    """Flight drive: run(until_ns) on the wall clock sleeps between frames; 0.2 s at 50 Hz
    covers frames 0..9 (run or skipped) and takes at least 9 periods of wall time
    (time.monotonic_ns). A stall of a whole frame just before the end can make the last
    frame run as frame 10, hence the upper bound 11."""
    clock = MonotonicClock()
    sched = Scheduler(SchedulerConfig(), clock)
    sched.add_task("t", lambda: None, "fast")
    sched.start()
    t0 = clock.now_ns()
    n = sched.run(until_ns=sched.epoch_ns + 200 * MS)  # type: ignore[operator]
    elapsed = clock.now_ns() - t0
    assert 10 <= n + sched.skipped_frames <= 11
    assert elapsed >= 9 * 20 * MS


def test_commands_restart_disable_enable() -> None:
    """Ground control of tasks: disable stops dispatch, enable resumes, restart un-faults."""
    sched = Scheduler(SchedulerConfig(), SimulatedClock())
    n = [0]

    def step() -> None:
        n[0] += 1
        if n[0] == 1:
            raise RuntimeError("first")

    sched.add_task("t", step, "fast")
    sched.run(frames=2)
    assert sched.tasks["t"].state == FAULTED and n[0] == 1
    from fsw.core.scheduler import TaskArgs

    sched.restart_task(TaskArgs(task="t"))
    sched.run(frames=2)
    assert n[0] == 3
    sched.disable_task(TaskArgs(task="t"))
    sched.run(frames=2)
    assert n[0] == 3
    sched.enable_task(TaskArgs(task="t"))
    sched.run(frames=1)
    assert n[0] == 4


def test_costless_clock_dispatch_equals_the_timed_dispatch() -> None:
    """On a ``SimulatedClock`` without a cost model the scheduler skips the begin/end
    marks (``_dispatch_free``). Reference: the general dispatch, forced by a cost model
    that charges 0 ns (the same clock behaviour): the same calls in the same frames, the
    same task statistics (a task that raises and restarts, a generator waiting on frames)
    and the same events."""
    config = SchedulerConfig(
        base_rate_hz=50, groups=[{"name": "fast", "rate_hz": 50}, {"name": "slow", "rate_hz": 10}]
    )
    results = []
    for clock in (SimulatedClock(), SimulatedClock(cost_model=lambda task: 0)):
        sched = Scheduler(config, clock)
        assert sched._free is (clock.costs_nothing)
        log: list[tuple[int, str]] = []

        def flaky(s: Scheduler = sched, lg: list[tuple[int, str]] = log) -> None:
            lg.append((s.frame_index, "flaky"))
            if s.frame_index % 7 == 3:
                raise RuntimeError("boom")

        def waiter(s: Scheduler = sched, lg: list[tuple[int, str]] = log) -> Any:
            while True:
                lg.append((s.frame_index, "waiter"))
                yield Frames(3)

        sched.add_task("flaky", flaky, "fast", restart="always")
        sched.add_task("waiter", waiter, "slow")
        sched.add_task("plain", lambda s=sched, lg=log: lg.append((s.frame_index, "p")), "slow")
        sched.run(frames=60)
        stats = [t.stats() for t in sched.tasks.values()]
        events = [(r.name, r.text) for r in sched.services.events.records()]
        results.append((log, stats, events))
    assert [
        SimulatedClock().costs_nothing,
        SimulatedClock(cost_model=lambda t: 0).costs_nothing,
    ] == [
        True,
        False,
    ]
    assert results[0] == results[1]


def _lockstep_trace(drive: str, jumps: dict[int, int]) -> list[Any]:
    """Frames of a 50/10/1 Hz scheduler with a task in 50 Hz, 10 Hz (offset 2) and 1 Hz
    groups (most frames run none of the slow ones) driven ``drive``-wise; ``jumps``: frame
    number -> extra ns the clock is pushed ahead before it (a slip)."""
    clock = SimulatedClock()
    config = SchedulerConfig(
        base_rate_hz=50,
        groups=[
            {"name": "fast", "rate_hz": 50},
            {"name": "medium", "rate_hz": 10, "offset_frames": 2},
            {"name": "slow", "rate_hz": 1},
        ],
    )
    sched = Scheduler(config, clock)
    log: list[Any] = []
    for name, group in (("m", "medium"), ("s", "slow")):
        sched.add_task(name, lambda n=name: log.append((n, sched.frame_index, clock.now_ns())),
                       group)  # fmt: skip
    sched.add_task("f", lambda: log.append(("f", sched.frame_t_ns, sched.late_ns)), "fast")
    out = []
    for i in range(130):
        if i in jumps:
            clock.advance_to(clock.now_ns() + jumps[i])
        if drive == "lockstep":
            k = sched.run_next_frame()
        else:  # what the SITL's flight handle did before ``run_next_frame``
            t = sched.next_frame_ns
            if t > clock.now_ns():
                clock.advance_to(t)
            k = sched.run_frame()
        s = sched
        row = (k, s.frame_index, s.frame_t_ns, s.late_ns, s._late_max_ns, s.frames_run)
        out.append((*row, s.skipped_frames, s.slips, clock.now_ns()))
    snap = sched.services.telemetry.snapshot()
    events = [(r.name, r.text) for r in sched.services.events.records()]
    return [out, log, [t.stats() for t in sched.tasks.values()], snap, events]


@pytest.mark.parametrize("jumps", [{}, {7: 3 * 20 * MS + 5}, {0: 11, 40: 1, 41: 20 * MS}])
def test_run_next_frame_equals_advance_then_run_frame(jumps: dict[int, int]) -> None:
    """``run_next_frame`` (the lock-step step with the no-slip bookkeeping written at once,
    empty frames dispatching nothing). Reference: ``clock.advance_to(next_frame_ns)`` then
    ``run_frame()``: the same frames, calls, times, lateness, slips, task statistics,
    housekeeping telemetry and events — in lock-step and with the clock pushed ahead."""
    assert _lockstep_trace("lockstep", jumps) == _lockstep_trace("general", jumps)
