"""Scheduler benchmark: dispatch cost per task activation against asyncio, and jitter.

Run: ``bolas bench scheduler --json`` (``--seconds`` shortens the jitter run).

What is measured, all in one process. The four dispatch measurements are interleaved
(``rounds`` rounds, each running a slice of every one) so that a change in machine load
affects them alike; the jitter run comes last.

``dispatch_us`` (median, p99)
    ``tasks`` plain step tasks (each calls the same empty ``work()`` function) in one
    50 Hz rate group, run for ``frames`` frames in all with ``Scheduler.run_frame()`` on
    a SimulatedClock (advanced to each frame's start, as the SITL runner does). Per frame:
    wall time of ``run_frame()`` [perf_counter_ns] divided by the activations in it. This
    includes everything the scheduler does per activation (state check, execution-time
    measurement through the clock, budget check, statistics) and per frame (frame index,
    slip check, housekeeping telemetry every 50 frames).
``dispatch_generator_us``
    The same with generator tasks (``work(); yield``), the closest analogue of coroutines.
``asyncio_dispatch_us`` (median)
    The fair asyncio equivalent: ``tasks`` coroutines, each ``while True: await tick;
    work()``, released together each frame by one ``Future.set_result`` (the way periodic
    tasks are written with asyncio); the frame ends when the last one has run (it resolves
    a ``done`` future the driver awaits). Per frame: wall time from ``set_result`` until
    the driver resumes, divided by ``tasks`` (one event loop per round; setting it up is
    not timed). asyncio does *no* execution-time measurement or budget check here, so the
    comparison favours asyncio.
``asyncio_call_soon_us`` (median)
    For reference, the cheapest asyncio dispatch: ``tasks`` ``loop.call_soon(callback)``
    per frame (no coroutine switch at all).
``ratio_vs_asyncio``
    ``dispatch_us.median / asyncio_dispatch_us.median`` (goal <= 0.5); the other ratios
    are given too.
``jitter_us`` (p50, p99, max)
    Frame-start lateness (actual start - nominal start of the frame) with the
    MonotonicClock (sleep, then spin for the last 1 ms) at 50 Hz, 50/10/1 Hz groups with a
    few trivial tasks, over ``jitter_seconds`` (goal p99 <= 1000 us), at the normal
    (``SCHED_OTHER``) priority.
``jitter_realtime_us`` (with ``--realtime``)
    The same run with the process at ``SCHED_FIFO`` priority 50 (how the flight main runs;
    see ``fsw/core/realtime.py``), restored to normal afterwards; the reason is given if
    the system refuses.
"""

from __future__ import annotations

import asyncio
import os
import time
from typing import Any

import numpy as np

from fsw.core.clock import MonotonicClock, SimulatedClock
from fsw.core.realtime import enter_realtime, leave_realtime
from fsw.core.scheduler import Scheduler, SchedulerConfig


def work() -> None:
    """The trivial task body both schedulers run."""


def _stats_us(per_activation_ns: list[float]) -> dict[str, float]:
    a = np.asarray(per_activation_ns, dtype=float) / 1e3
    return {
        "median": float(np.median(a)),
        "p99": float(np.percentile(a, 99)),
        "mean": float(a.mean()),
    }


def _base_rate_only() -> SchedulerConfig:
    return SchedulerConfig(base_rate_hz=50.0, groups=({"name": "fast", "rate_hz": 50.0},))


class OurRun:
    """``tasks`` trivial tasks (plain or generator) in one 50 Hz group on a SimulatedClock."""

    def __init__(self, tasks: int, generator: bool = False) -> None:
        self.sched = Scheduler(_base_rate_only(), SimulatedClock())
        self.tasks = tasks

        def gen_task():  # type: ignore[no-untyped-def]
            while True:
                work()
                yield

        for i in range(tasks):
            self.sched.add_task(f"t{i}", gen_task if generator else work, "fast")
        self.frames = 0
        self.chunk(50, [])  # warm-up

    def chunk(self, frames: int, out: list[float]) -> None:
        """Run ``frames`` frames, appending wall time / activation [ns] of each."""
        sched = self.sched
        clock = sched.clock
        period = sched.period_ns
        perf = time.perf_counter_ns
        for _ in range(frames):
            clock.advance_to(self.frames * period)  # type: ignore[attr-defined]
            self.frames += 1
            t0 = perf()
            sched.run_frame()
            out.append((perf() - t0) / self.tasks)

    def check(self) -> None:
        for t in self.sched.tasks.values():
            if t.activations < self.frames - 1:
                raise AssertionError(f"task {t.name} ran {t.activations} of {self.frames} frames")


async def _asyncio_coroutines(tasks: int, frames: int) -> list[float]:
    loop = asyncio.get_running_loop()
    tick: list[asyncio.Future[None]] = [loop.create_future()]
    done: list[asyncio.Future[None]] = [loop.create_future()]
    remaining = [0]

    async def periodic() -> None:
        while True:
            await tick[0]
            work()
            remaining[0] -= 1
            if remaining[0] == 0:
                done[0].set_result(None)

    workers = [loop.create_task(periodic()) for _ in range(tasks)]
    for _ in range(3):
        await asyncio.sleep(0)  # every worker now waits on tick[0]
    perf = time.perf_counter_ns
    out: list[float] = []
    for k in range(frames + 10):
        current = tick[0]
        tick[0] = loop.create_future()
        done[0] = loop.create_future()
        remaining[0] = tasks
        t0 = perf()
        current.set_result(None)
        await done[0]
        dt = perf() - t0
        if k >= 10:
            out.append(dt / tasks)
    for w in workers:
        w.cancel()
    await asyncio.gather(*workers, return_exceptions=True)
    return out


async def _asyncio_call_soon(tasks: int, frames: int) -> list[float]:
    loop = asyncio.get_running_loop()
    remaining = [0]
    done: list[asyncio.Future[None]] = [loop.create_future()]

    def callback() -> None:
        work()
        remaining[0] -= 1
        if remaining[0] == 0:
            done[0].set_result(None)

    perf = time.perf_counter_ns
    out: list[float] = []
    for k in range(frames + 10):
        done[0] = loop.create_future()
        remaining[0] = tasks
        t0 = perf()
        for _ in range(tasks):
            loop.call_soon(callback)
        await done[0]
        dt = perf() - t0
        if k >= 10:
            out.append(dt / tasks)
    return out


def measure_jitter(seconds: float, rate_hz: float = 50.0) -> dict[str, Any]:
    """Frame-start lateness [us] on the MonotonicClock over ``seconds``."""
    sched = Scheduler(SchedulerConfig(base_rate_hz=rate_hz), MonotonicClock())
    late: list[int] = []
    sched.add_task("recorder", lambda: late.append(sched.late_ns), "fast", priority=-1000)
    for group in ("fast", "medium", "slow"):
        for i in range(3):
            sched.add_task(f"{group}{i}", work, group)
    sched.start()
    sched.run(until_ns=sched.epoch_ns + round(seconds * 1e9))  # type: ignore[operator]
    a = np.asarray(late, dtype=float) / 1e3
    return {
        "p50": float(np.percentile(a, 50)),
        "p99": float(np.percentile(a, 99)),
        "max": float(a.max()),
        "frames": len(late),
        "skipped_frames": sched.skipped_frames,
        "seconds": seconds,
        "rate_hz": rate_hz,
    }


def run_benchmark(
    tasks: int = 100,
    frames: int = 2000,
    jitter_seconds: float = 10.0,
    rounds: int = 10,
    realtime: bool = False,
) -> dict[str, Any]:
    """Every number above from one run (see module docstring).

    The four dispatch measurements are interleaved in ``rounds`` rounds of
    ``frames / rounds`` frames each, so a change in machine load hits all of them alike.
    """
    per_round = max(1, frames // rounds)
    plain, gen = OurRun(tasks), OurRun(tasks, generator=True)
    samples: dict[str, list[float]] = {"plain": [], "gen": [], "coro": [], "soon": []}
    for _ in range(rounds):
        plain.chunk(per_round, samples["plain"])
        gen.chunk(per_round, samples["gen"])
        samples["coro"] += asyncio.run(_asyncio_coroutines(tasks, per_round))
        samples["soon"] += asyncio.run(_asyncio_call_soon(tasks, per_round))
    plain.check()
    gen.check()
    ours = _stats_us(samples["plain"])
    ours_gen = _stats_us(samples["gen"])
    coro = _stats_us(samples["coro"])
    soon = _stats_us(samples["soon"])
    jitter = measure_jitter(jitter_seconds)
    extra: dict[str, Any] = {}
    if realtime:
        state = enter_realtime(50)
        if state.ok:
            try:
                extra["jitter_realtime_us"] = measure_jitter(jitter_seconds)
            finally:
                leave_realtime()
        else:
            extra["jitter_realtime_us"] = {"unavailable": state.reason}
    load = os.getloadavg()
    return {
        "dispatch_us": ours,
        "dispatch_generator_us": ours_gen,
        "asyncio_dispatch_us": coro,
        "asyncio_call_soon_us": soon,
        "ratio_vs_asyncio": ours["median"] / coro["median"],
        "ratio_generator_vs_asyncio": ours_gen["median"] / coro["median"],
        "ratio_vs_asyncio_call_soon": ours["median"] / soon["median"],
        "jitter_us": jitter,
        **extra,
        "goals": {
            "ratio_vs_asyncio_le_0.5": ours["median"] / coro["median"] <= 0.5,
            "jitter_p99_le_1000us": jitter["p99"] <= 1000.0,
            **(
                {"jitter_realtime_p99_le_1000us": extra["jitter_realtime_us"]["p99"] <= 1000.0}
                if "p99" in extra.get("jitter_realtime_us", {})
                else {}
            ),
        },
        "setup": {
            "tasks_per_frame": tasks,
            "frames": per_round * rounds,
            "rounds": rounds,
            "python": ".".join(map(str, __import__("sys").version_info[:3])),
            "cpu_count": os.cpu_count(),
            "loadavg_1_5_15": [round(x, 2) for x in load],
            "median_of": "per-frame time / activations",
        },
    }
