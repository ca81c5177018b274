"""``BenchServer``: the emulators of one module and a ``BenchPlant`` in wall-clock real
time, each device on its real port (``BenchConfig``), until stopped.

One thread, nothing busy-waits: each pass steps the plant up to wall time (plant time
0 = start of ``run``, step ``plant_dt_s``; emulators ``prepare`` before and ``advance``
after each step, as in ``sim.devices.rig``), moves the bytes and frames that are due on
every wire (``sim.bench.wire``), lets each endpoint answer, then waits in ``select`` on
all port descriptors until the next byte, frame or plant step is due (at most
``poll_s``).

Outputs: ``ports()`` (what the flight side must open: the pty slave paths, the CAN
channels), ``truth()`` (the plant's time series, stamped on CLOCK_MONOTONIC so the flight
process's readings, stamped on the same clock by ``fsw.core.clock.MonotonicClock``, can be
compared; emulator and endpoint counters; bus statistics).
"""

from __future__ import annotations

import contextlib
import os
import select
import threading
import time
import tty
from collections.abc import Callable
from typing import Any

import numpy as np

from drivers.registry import spec_of
from drivers.transports.can_bus import PythonCanBus
from drivers.transports.fd_stream import FdByteStream
from drivers.transports.serial_port import SerialByteStream
from sim.bench.config import PTY, BenchConfig
from sim.bench.plant import BenchPlant
from sim.bench.wire import CanHub, PacedStream
from sim.devices.catalog import make_emulator, make_endpoint


def open_pty() -> tuple[int, int, str]:
    """A raw pty pair: (master fd, slave fd, slave path). The bench keeps the slave open
    so the master never sees EIO while the flight side (re)opens the path."""
    master, slave = os.openpty()
    tty.setraw(slave)
    os.set_blocking(master, False)
    return master, slave, os.ttyname(slave)


class BenchServer:
    """See module docstring. ``clock``: wall clock in seconds (CLOCK_MONOTONIC)."""

    def __init__(self, config: BenchConfig, clock: Callable[[], float] = time.monotonic) -> None:
        self.config = config
        self.clock = clock
        p = config.plant
        self.plant = BenchPlant(
            w_B=np.array(p.w_B_radps, dtype=float),
            q_IB=np.array(p.q_IB, dtype=float),
            inertia_kgm2=np.array(p.inertia_kgm2, dtype=float),
            b_I_t=np.array(p.b_I_t, dtype=float),
            sun_I=None if p.sun_I is None else np.array(p.sun_I, dtype=float),
            mass_kg=p.mass_kg,
            wheel_speed=np.array(p.wheel_speed_radps, dtype=float),
        )
        self.emulators: dict[str, Any] = {}
        self.streams: dict[str, PacedStream] = {}
        self.hubs: dict[str, CanHub] = {}
        self.endpoints: dict[str, Any] = {}
        self._fds: list[int] = []
        self._keep: list[int] = []
        self._ports: dict[str, Any] = {"serial": {}, "can": {}}
        self._closers: list[Callable[[], None]] = []
        self.samples: list[dict[str, Any]] = []
        self._steps = 0
        self.t_start = clock()
        self.wall_s = 0.0
        self.passes = 0
        try:
            self._open()
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ building
    def _emulator(self, name: str) -> Any:
        spec, unit = spec_of(name)
        return make_emulator(spec, self.plant, unit, spec.default_config().node_of(unit))

    def _open(self) -> None:
        cfg, faults, clock = self.config, self.config.faults, self.clock
        for pname, port in cfg.serial.items():
            if port.path == PTY:
                master, slave, path = open_pty()
                self._keep.append(slave)
                raw: Any = FdByteStream(master)
                fd = master
            else:
                raw = SerialByteStream.open(port.path, port.baudrate)
                path, fd = port.path, raw.port.fileno()
            stream = PacedStream(raw, port.baudrate, clock, pace=port.paced)
            self._closers.append(stream.close)
            self.streams[pname] = stream
            self._fds.append(fd)
            emu = self._emulator(port.device)
            self.emulators[port.device] = emu
            spec, _ = spec_of(port.device)
            self.endpoints[port.device] = make_endpoint(spec, stream, emu, faults.get(port.device))
            self._ports["serial"][pname] = {
                "device": port.device, "path": path, "baudrate": port.baudrate,
                "paced": port.paced,
            }  # fmt: skip
        for cname, cport in cfg.can.items():
            bus = PythonCanBus.open(cport.bus)
            self._closers.append(bus.close)
            assert cport.bus.bitrate is not None
            hub = CanHub(
                bus, cport.bus.bitrate, clock, fd=cport.bus.fd,
                data_bitrate=cport.bus.data_bitrate, window_s=cport.window_s,
            )  # fmt: skip
            self.hubs[cname] = hub
            with contextlib.suppress(Exception):
                fd = bus.bus.fileno()
                if isinstance(fd, int) and fd >= 0:
                    self._fds.append(fd)
            for dev in cport.devices:
                emu = self._emulator(dev)
                self.emulators[dev] = emu
                spec, _ = spec_of(dev)
                self.endpoints[dev] = make_endpoint(spec, hub.node(dev), emu, faults.get(dev))
            self._ports["can"][cname] = {
                **cport.bus.model_dump(mode="json"), "devices": list(cport.devices),
            }  # fmt: skip

    def ports(self) -> dict[str, Any]:
        """What the flight side opens: serial paths and CAN channels, by port name."""
        return self._ports

    # ------------------------------------------------------------------ running
    def _step_plant(self, t_target: float) -> None:
        dt = self.config.bench.plant_dt_s
        every = self.config.bench.truth_every
        emus = list(self.emulators.values())
        plant = self.plant
        while plant.t + dt <= t_target:
            for e in emus:
                e.prepare(dt)
            plant.advance(dt)
            for e in emus:
                e.advance()
            self._steps += 1
            if self._steps % every == 0:
                self.samples.append(self._sample())
            radio = self.emulators.get("radio")
            if radio is not None and len(radio.air_out) > 256:
                del radio.air_out[:-256]

    def _sample(self) -> dict[str, Any]:
        s = self.plant.truth()
        s["t_mono_s"] = self.t_start + self.plant.t
        bat = self.emulators.get("battery")
        if bat is not None:
            s["battery_soc"] = float(bat.model.soc)
            s["battery_voltage_v"] = float(bat.model.voltage_v())
        noz = self.emulators.get("nozzle")
        if noz is not None:
            s["pulses_fired"] = int(noz.model.pulses_fired)
        return s

    def service_once(self) -> None:
        """One pass: plant up to now, wires, endpoints, wires again."""
        now = self.clock()
        self._step_plant(now - self.t_start)
        for s in self.streams.values():
            s.pump(now)
        for h in self.hubs.values():
            h.pump(now)
        for e in self.endpoints.values():
            e.service(0.0)
        now = self.clock()
        for h in self.hubs.values():
            h.pump(now)
        self.passes += 1

    def _wires(self) -> list[PacedStream | CanHub]:
        return [*self.streams.values(), *self.hubs.values()]

    def _wait(self) -> None:
        now = self.clock()
        due = self.t_start + self.plant.t + self.config.bench.plant_dt_s
        for w in self._wires():
            t = w.next_due()
            if t is not None:
                due = min(due, t)
        timeout = min(max(due - now, 0.0), self.config.bench.poll_s)
        if timeout <= 0.0:
            return
        if self._fds:
            select.select(self._fds, [], [], timeout)
        else:
            time.sleep(timeout)

    def run(self, seconds: float | None = None, stop: threading.Event | None = None) -> None:
        """Serve until ``stop`` is set or ``seconds`` of wall time have passed."""
        self.t_start = self.clock()
        self.samples.append(self._sample())
        for w in self._wires():
            w.t0 = self.t_start
        end = None if seconds is None else self.t_start + seconds
        try:
            while not (stop is not None and stop.is_set()):
                if end is not None and self.clock() >= end:
                    break
                self.service_once()
                self._wait()
        finally:
            self.wall_s = self.clock() - self.t_start

    # ------------------------------------------------------------------ results
    def truth(self) -> dict[str, Any]:
        """The plant's time series and every counter (JSON-able)."""
        now = self.clock()
        endpoints = {}
        for name, e in self.endpoints.items():
            endpoints[name] = {
                "requests": e.requests, "bad_requests": e.bad_requests,
                "replies_sent": e.replies_sent, "dropped": e.faults.dropped,
                "corrupted": e.faults.corrupted, "faults": e.faults.config.model_dump(),
            }  # fmt: skip
        emus: dict[str, Any] = {}
        if "nozzle" in self.emulators:
            emus["nozzle"] = {"pulses_fired": int(self.emulators["nozzle"].model.pulses_fired)}
        if "battery" in self.emulators:
            m = self.emulators["battery"].model
            emus["battery"] = {"soc": float(m.soc), "voltage_v": float(m.voltage_v())}
        if "radio" in self.emulators:
            emus["radio"] = {"packets_on_air": int(self.emulators["radio"].sent)}
        return {
            "wall_s": self.wall_s,
            "plant_t_s": self.plant.t,
            "t_start_mono_s": self.t_start,
            "passes": self.passes,
            "ports": self._ports,
            "serial": {n: s.stats(now) for n, s in self.streams.items()},
            "can": {n: h.stats(now) for n, h in self.hubs.items()},
            "endpoints": endpoints,
            "emulators": emus,
            "samples": self.samples,
        }

    def close(self) -> None:
        """Close every port."""
        for c in self._closers:
            with contextlib.suppress(OSError):
                c()
        for fd in self._keep:
            with contextlib.suppress(OSError):
                os.close(fd)
        self._closers, self._keep = [], []
