"""Where cases run: in this process, on local cores, or on a Dask distributed cluster.

Every executor takes the cases still to run and a ``sink`` that records one finished case
(called only in this, the coordinating, process, so the log has one writer). Results are
the same whichever executor ran them: a case depends only on its arguments.

* ``serial`` (``--workers 1``): in this process, in index order.
* ``local`` (default, ``--workers K``, K = ``os.cpu_count()`` unless given):
  ``concurrent.futures.ProcessPoolExecutor`` with at most ``2 K`` cases in flight. Worker
  processes ignore SIGINT, so Ctrl-C stops submitting, lets the running cases finish and
  records them (Ctrl-C again abandons them: they run again on resume).
* ``dask`` (``--scheduler tcp://host:port``): ``distributed.Client`` on an existing
  cluster, at most ``4 ×`` its threads in flight. The workers need this package installed
  (the same version: results are compared bit for bit with local runs only on the same
  machine type and library versions).

On interrupt every executor re-raises ``KeyboardInterrupt`` after recording what finished.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from sim.campaign.runners import execute_case

Task = tuple[Any, ...]  # arguments of execute_case
Sink = Callable[[dict[str, Any]], None]


def run_serial(tasks: Iterable[Task], sink: Sink) -> None:
    for task in tasks:
        sink(execute_case(*task))


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_local(tasks: Iterable[Task], sink: Sink, workers: int) -> None:
    """Cases on ``workers`` local processes (see the module docstring)."""
    from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait

    todo: Iterator[Task] = iter(tasks)
    window = 2 * workers
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_ignore_sigint)
    running: set[Future[dict[str, Any]]] = set()

    def fill() -> None:
        while len(running) < window:
            task = next(todo, None)
            if task is None:
                return
            running.add(pool.submit(execute_case, *task))

    try:
        fill()
        while running:
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for fut in done:
                running.discard(fut)
                sink(fut.result())  # a KeyboardInterrupt raised by a case surfaces here
            fill()
    except KeyboardInterrupt:
        _drain_local(pool, running, sink)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _drain_local(pool: Any, running: set[Any], sink: Sink) -> None:
    """After an interrupt: cancel what has not started, record what finishes."""
    from concurrent.futures import wait

    started = {f for f in running if not f.cancel()}
    if started:
        print(
            f"campaign: interrupted; finishing the {len(started)} case(s) already handed to "
            "workers (Ctrl-C again to abandon them)",
            file=sys.stderr,
        )
    try:
        wait(started)
    except KeyboardInterrupt:
        for proc in list(getattr(pool, "_processes", {}).values()):
            proc.terminate()
        started = {f for f in started if f.done()}
    for fut in started:
        if fut.done() and not fut.cancelled() and fut.exception() is None:
            sink(fut.result())


def run_dask(tasks: Iterable[Task], sink: Sink, scheduler: str) -> None:
    """Cases on the Dask cluster whose scheduler is at ``scheduler`` (``tcp://host:port``)."""
    from distributed import Client, as_completed

    try:
        client = Client(scheduler, timeout="20s")
    except OSError as error:
        raise ValueError(
            f"--scheduler {scheduler!r}: cannot reach the scheduler ({error})"
        ) from None
    outstanding: set[Any] = set()
    try:
        threads = max(1, sum(client.nthreads().values()))
        todo: Iterator[Task] = iter(tasks)

        def submit() -> Any:
            task = next(todo, None)
            if task is None:
                return None
            fut = client.submit(execute_case, *task, pure=False)
            outstanding.add(fut)
            return fut

        first = [f for f in (submit() for _ in range(4 * threads)) if f is not None]
        try:
            queue = as_completed(first)
            for fut in queue:
                outstanding.discard(fut)
                sink(fut.result())
                nxt = submit()
                if nxt is not None:
                    queue.add(nxt)
        except KeyboardInterrupt:
            for fut in list(outstanding):
                if fut.status == "finished":
                    sink(fut.result())
            client.cancel([f for f in outstanding if f.status != "finished"])
            raise
    finally:
        client.close()
