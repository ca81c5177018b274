"""Per-frame cost of one module (apps + drivers + the emulators' replies) by phase.

Run: ``.venv/bin/python -m tests.fsw.flight.bench_frame_cost [PHASE ...]`` (default
LATCHED MAPPING DISPOSAL APPROACH). Each phase is measured over 5 interleaved rounds of
500 frames (10 s of flight time, so the 1 Hz and 0.1 Hz work is included); the rig and
the plant step are timed apart (they belong to the SITL). CPU time of this thread
(``time.thread_time``), so a loaded machine inflates it less than wall time. Prints min
and median µs/frame.
Not a test (no ``test_`` prefix): timings depend on the machine's load.
"""

from __future__ import annotations

import sys
import time

from fsw.core.modes import SEQUENCE, Mode
from fsw.flight import FlightConfig, build_module, memory_transports
from sim.devices.plant import StandalonePlant
from sim.devices.rig import InMemoryRig


def setup(mode: Mode):
    plant = StandalonePlant()
    rig = InMemoryRig(plant)
    m = build_module(FlightConfig.for_module(1), memory_transports(rig), key=bytes(range(32)))
    m.core.parameters.set("capture.AUTO", False)
    for md in SEQUENCE[1 : SEQUENCE.index(mode) + 1]:
        m.core.modes.request(md, "bench")
    return plant, rig, m


def main(phases: list[str]) -> None:
    cases = {p: setup(Mode[p]) for p in phases}
    flight: dict[str, list[float]] = {p: [] for p in phases}
    sim: dict[str, list[float]] = {p: [] for p in phases}
    for _ in range(5):
        for p, (plant, rig, m) in cases.items():
            fl = sm = 0.0
            for _ in range(500):
                a = time.thread_time()
                m.step()
                b = time.thread_time()
                rig.prepare(0.02)
                plant.advance(0.02)
                rig.advance()
                fl += b - a
                sm += time.thread_time() - b
            flight[p].append(fl / 500 * 1e6)
            sim[p].append(sm / 500 * 1e6)
    for p in phases:
        f, s = sorted(flight[p]), sorted(sim[p])
        print(f"{p:10s} flight+drivers min {f[0]:6.1f} median {f[2]:6.1f} µs/frame; "
              f"rig+plant step min {s[0]:6.1f} median {s[2]:6.1f}")  # fmt: skip


if __name__ == "__main__":
    main(sys.argv[1:] or ["LATCHED", "MAPPING", "DISPOSAL", "APPROACH"])
