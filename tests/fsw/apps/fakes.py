"""Fake hal devices and a fake packet link for the app tests (plain Python, no wires)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fsw.core.executive import FlightCore
from fsw.core.modes import Mode
from hal.devices.battery import BatteryTelemetry
from hal.devices.imu import ImuReading
from hal.devices.magnetorquer import MagnetorquerTelemetry
from hal.devices.nozzle import NozzleTelemetry
from hal.devices.valve import ValveState, ValveTelemetry
from hal.devices.wheel import WheelMode, WheelTelemetry
from hal.gripper import GripperTelemetry
from hal.health import CommandResult, DeviceHealth
from hal.packet_link import LinkInbox
from hal.tether import TetherReading


def now_s(core: FlightCore) -> float:
    return core.clock.now_ns() * 1e-9


def step_core(core: FlightCore, frames: int = 1) -> None:
    """Advance the simulated clock to each next frame and run it."""
    for _ in range(frames):
        core.clock.advance_to(core.scheduler.next_frame_ns)  # type: ignore[attr-defined]
        core.run_frame()


def force_mode(core: FlightCore, target: Mode) -> None:
    """Walk the mode table forward to ``target`` (the table allows one step at a time)."""
    from fsw.core.modes import SEQUENCE

    for m in SEQUENCE[SEQUENCE.index(core.modes.mode) + 1 : SEQUENCE.index(target) + 1]:
        assert core.modes.request(m, "test")


@dataclass
class FakeImu:
    source: Callable[[], tuple[np.ndarray, np.ndarray]]
    t: Callable[[], float]
    valid: bool = True
    health: DeviceHealth = field(default_factory=DeviceHealth)

    def read(self) -> ImuReading:
        w, b = self.source()
        return ImuReading(t_s=self.t(), valid=self.valid, w_B_radps=w.copy(), b_B_t=b.copy())


@dataclass
class FakeMtq:
    dipole: np.ndarray = field(default_factory=lambda: np.zeros(3))
    health: DeviceHealth = field(default_factory=DeviceHealth)

    def set_dipole_am2(self, m: np.ndarray) -> CommandResult:
        self.dipole = np.asarray(m, dtype=float).copy()
        return CommandResult(True, 0.0)

    def read_telemetry(self) -> MagnetorquerTelemetry:
        return MagnetorquerTelemetry(t_s=0.0, m_B_am2=self.dipole.copy())


@dataclass
class FakeWheel:
    torque: float = 0.0
    speed: float = 0.0
    speed_limited: bool = False
    mode: WheelMode = WheelMode.IDLE
    health: DeviceHealth = field(default_factory=DeviceHealth)

    def set_torque_nm(self, torque_nm: float) -> CommandResult:
        self.torque, self.mode = torque_nm, WheelMode.TORQUE
        return CommandResult(True, 0.0)

    def set_speed_radps(self, speed_radps: float) -> CommandResult:
        return CommandResult(True, 0.0)

    def idle(self) -> CommandResult:
        self.torque, self.mode = 0.0, WheelMode.IDLE
        return CommandResult(True, 0.0)

    def set_limits(self, a: float, b: float) -> CommandResult:
        return CommandResult(True, 0.0)

    def read_telemetry(self) -> WheelTelemetry:
        return WheelTelemetry(
            t_s=0.0, speed_radps=self.speed, current_a=0.0, torque_cmd_nm=self.torque,
            mode=self.mode, speed_limited=self.speed_limited,
        )  # fmt: skip


@dataclass
class FakeNozzle:
    fired: list[tuple[int, float]] = field(default_factory=list)
    ok: bool = True
    health: DeviceHealth = field(default_factory=DeviceHealth)

    def fire(self, mask: int, pulse_s: float) -> CommandResult:
        if self.ok:
            self.fired.append((mask, pulse_s))
        return CommandResult(self.ok, 0.0)

    def set_heater(self, on: bool, setpoint_k: float) -> CommandResult:
        return CommandResult(True, 0.0)

    def read_telemetry(self) -> NozzleTelemetry:
        return NozzleTelemetry(t_s=0.0)


@dataclass
class FakeBattery:
    soc: float = 0.9
    switches: list[bool] = field(default_factory=lambda: [True] * 8)
    log: list[tuple[int, bool]] = field(default_factory=list)
    health: DeviceHealth = field(default_factory=DeviceHealth)

    def read_telemetry(self) -> BatteryTelemetry:
        return BatteryTelemetry(
            t_s=0.0, voltage_v=7.4, current_a=0.0, state_of_charge=self.soc,
            temperature_k=293.0, solar_power_w=1.0, load_power_w=2.0,
            load_switches=tuple(self.switches),
        )  # fmt: skip

    def set_load_switch(self, index: int, on: bool) -> CommandResult:
        self.switches[index] = on
        self.log.append((index, on))
        return CommandResult(True, 0.0)


@dataclass
class FakeValve:
    state: ValveState = ValveState.CLOSED
    pressure_pa: float = 0.0
    calls: list[str] = field(default_factory=list)
    health: DeviceHealth = field(default_factory=DeviceHealth)

    def _ok(self, name: str, ok: bool = True) -> CommandResult:
        self.calls.append(name)
        return CommandResult(ok, 0.0)

    def arm(self) -> CommandResult:
        self.state = ValveState.ARMED
        return self._ok("arm")

    def disarm(self) -> CommandResult:
        self.state = ValveState.CLOSED
        return self._ok("disarm")

    def open(self) -> CommandResult:
        if self.state is not ValveState.ARMED:
            return self._ok("open", False)
        self.state = ValveState.OPEN
        return self._ok("open")

    def close(self) -> CommandResult:
        self.state = ValveState.CLOSED
        return self._ok("close")

    def read_telemetry(self) -> ValveTelemetry:
        return ValveTelemetry(t_s=0.0, state=self.state, pressure_pa=self.pressure_pa)


@dataclass
class FakeTether:
    tension_n: float = 0.0
    health: DeviceHealth = field(default_factory=DeviceHealth)

    def read(self) -> TetherReading:
        return TetherReading(t_s=0.0, tension_n=self.tension_n)


@dataclass
class FakeGripper:
    latched: bool = False
    engaged: int = 0
    latch_on_engage: bool = True
    contact: bool = False  # the contact switch (also closed while latched)
    health: DeviceHealth = field(default_factory=DeviceHealth)

    def engage(self) -> CommandResult:
        self.engaged += 1
        self.latched = self.latch_on_engage
        return CommandResult(True, 0.0)

    def release(self) -> CommandResult:
        self.latched = False
        return CommandResult(True, 0.0)

    def read_telemetry(self) -> GripperTelemetry:
        return GripperTelemetry(
            t_s=0.0,
            contact=self.contact or self.latched,
            latched=self.latched,
            engaged_fraction=0.9,
        )


@dataclass
class FakeLink:
    """Records what is sent; ``inbox`` is handed out by the next ``poll``."""

    inbox: LinkInbox = field(default_factory=LinkInbox)
    hk: list[tuple[float, list[Any], int]] = field(default_factory=list)
    structures: list[tuple[float, int, int, list[Any]]] = field(default_factory=list)
    events: list[tuple[float, int, list[Any], int]] = field(default_factory=list)
    completions: list[tuple[Any, bool, str]] = field(default_factory=list)
    crosslink: list[tuple[float, list[Any]]] = field(default_factory=list)
    beacon: tuple[bool, float, bytes] | None = None

    def poll(self, now_s: float) -> LinkInbox:
        out, self.inbox = self.inbox, LinkInbox()
        return out

    def send_housekeeping(self, t_s: float, samples: Any, structure_id: int = 0) -> CommandResult:
        self.hk.append((t_s, list(samples), structure_id))
        return CommandResult(True, t_s)

    def send_structure(
        self, t_s: float, structure_id: int, valid_mask: int, values: Any
    ) -> CommandResult:
        self.structures.append((t_s, structure_id, valid_mask, list(values)))
        return CommandResult(True, t_s)

    def send_event(self, t_s: float, event_id: int, args: Any, severity: int) -> CommandResult:
        self.events.append((t_s, event_id, list(args), severity))
        return CommandResult(True, t_s)

    def send_completion(
        self, t_s: float, command: Any, ok: bool, detail: str = ""
    ) -> CommandResult:
        self.completions.append((command, ok, detail))
        return CommandResult(True, t_s)

    def send_crosslink(self, t_s: float, samples: Any) -> CommandResult:
        self.crosslink.append((t_s, list(samples)))
        return CommandResult(True, t_s)

    def set_beacon(self, enabled: bool, period_s: float, payload: bytes) -> CommandResult:
        self.beacon = (enabled, period_s, payload)
        return CommandResult(True, 0.0)

    def counters(self) -> dict[str, int]:
        return {}
