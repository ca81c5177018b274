"""CAN drivers over a pty pair: python-can's ``serial`` interface on real tty devices.

A CAN-over-UART bench adapter is a tty; here each device gets a virtual null-modem cable —
two pty pairs whose master ends a thread bridges (what ``socat pty pty`` does), so both
the driver and the emulator open a real tty path with python-can. Classic CAN frames only:
python-can's serial framing has no FD (IMU_TLM is FD and goes over CAN FD buses).
Reference: the emulator's own state after the commands, as in the ``virtual`` round trip.
"""

from __future__ import annotations

import contextlib
import os
import select
import threading
import time
import tty
from collections.abc import Iterator

import numpy as np
import pytest

from drivers.devices import (
    BatteryDriver,
    MagnetorquerDriver,
    NozzleDriver,
    ReactionWheelDriver,
    ValveDriver,
)
from drivers.link import LinkPolicy
from drivers.transports import CanBusConfig, PythonCanBus
from hal.devices.valve import ValveState
from sim.devices.battery import BatteryEmulator
from sim.devices.endpoints import BackgroundServer, CanEndpoint
from sim.devices.magnetorquer import MagnetorquerEmulator
from sim.devices.nozzle import NozzleEmulator
from sim.devices.plant import StandalonePlant
from sim.devices.valve import ValveEmulator
from sim.devices.wheel import WheelEmulator

POLICY = LinkPolicy(timeout_s=0.5, retries=2)


class NullModems:
    """``n`` virtual null-modem cables: ``ends[i] = (tty path A, tty path B)``."""

    def __init__(self, n: int) -> None:
        self.fds: list[int] = []
        self.pairs: list[tuple[int, int]] = []
        self.ends: list[tuple[str, str]] = []
        for _ in range(n):
            (ma, sa), (mb, sb) = os.openpty(), os.openpty()
            for fd in (sa, sb):
                tty.setraw(fd)
            self.fds += [ma, sa, mb, sb]
            self.pairs.append((ma, mb))
            self.ends.append((os.ttyname(sa), os.ttyname(sb)))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._bridge, daemon=True)
        self._thread.start()

    def _bridge(self) -> None:
        peer = {a: b for a, b in self.pairs} | {b: a for a, b in self.pairs}
        while not self._stop.is_set():
            ready, _, _ = select.select(list(peer), [], [], 0.01)
            for fd in ready:
                try:
                    os.write(peer[fd], os.read(fd, 4096))
                except OSError:
                    continue

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        for fd in self.fds:
            os.close(fd)


@pytest.fixture
def cables() -> Iterator[NullModems]:
    modems = NullModems(7)
    yield modems
    modems.close()


def test_classic_can_drivers_over_pty_pairs(cables: NullModems) -> None:
    plant = StandalonePlant()
    emus = [WheelEmulator(plant, i) for i in range(3)] + [
        BatteryEmulator(plant), ValveEmulator(plant), NozzleEmulator(plant),
        MagnetorquerEmulator(plant),
    ]  # fmt: skip
    buses: list[PythonCanBus] = []

    def bus(path: str) -> PythonCanBus:
        b = PythonCanBus.open(CanBusConfig(interface="serial", channel=path))
        buses.append(b)
        return b

    device_ends = [bus(dev) for _, dev in cables.ends]
    host = iter(bus(obc) for obc, _ in cables.ends)
    endpoints = [CanEndpoint(device_ends[i], e, clock=time.monotonic) for i, e in enumerate(emus)]
    clock = time.monotonic
    wheels = [ReactionWheelDriver(next(host), i, clock, POLICY) for i in range(3)]
    battery = BatteryDriver(next(host), 0, clock, POLICY)
    valve = ValveDriver(next(host), 0, clock, POLICY)
    nozzle = NozzleDriver(next(host), 0, clock, POLICY)
    mtq = MagnetorquerDriver(next(host), 0, clock, POLICY)
    try:
        # one server thread per line: python-can's serial reader gives each frame the
        # receive timeout, so a short shared poll could cut a frame that is mid-cable
        with contextlib.ExitStack() as servers:
            for endpoint in endpoints:
                servers.enter_context(BackgroundServer(endpoint, poll_s=0.05))
            assert all(w.set_torque_nm(0.0005 * (i + 1)).ok for i, w in enumerate(wheels))
            tel = [w.read_telemetry() for w in wheels]
            bat = battery.read_telemetry()
            assert valve.arm().ok and valve.open().ok
            vt = valve.read_telemetry()
            assert nozzle.fire(0b0101, 0.01).ok
            nt = nozzle.read_telemetry()
            assert mtq.set_dipole_am2(np.array([0.0, 0.1, 0.0])).ok
    finally:
        for b in buses:
            b.close()
    assert [t.torque_cmd_nm for t in tel] == pytest.approx([0.0005, 0.001, 0.0015], abs=1e-6)
    assert bat.valid and bat.state_of_charge == pytest.approx(0.8, abs=0.005)
    assert vt.state is ValveState.OPEN
    assert nt.firing_mask == 0b0101
    assert np.allclose(plant.dipole_am2, [0.0, 0.1, 0.0], atol=1e-4)
    for driver in (*wheels, battery, valve, nozzle, mtq):
        h = driver.health
        assert h.corrupt_frames == 0 and h.timeouts == 0, h
