"""Flight modules for the SITL: one ``FlightCore`` per module with its own clock.

``make_module`` uses the flight composition root ``fsw.flight.build_module(config,
transports=…, clock=…)`` — the same apps and drivers as on the module — with the rig's
host-side transport endpoints (``rig.host_transports()``: device name → hal transport). While that
root does not exist yet, ``HarnessModule`` stands in: a bare ``FlightCore`` with one
component that exercises every driver over its wire each frame (IMU and wheels at 50 Hz,
the rest at 1 Hz) and publishes what it reads. The harness flies no mission: it changes
no mode, fires nothing and inflates nothing (the SITL reports ``flight: "harness"``).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from drivers.registry import DEVICES, DeviceSet
from fsw.core.clock import SimulatedClock
from fsw.core.component import Component
from fsw.core.executive import FlightCore
from fsw.core.modes import Mode
from fsw.core.telemetry import TelemetrySpec, TlmType
from sim.devices.rig import InMemoryRig


class DriverProbe(Component):
    """Harness component: reads every device through its driver, publishes the values."""

    NAME = "sitl_probe"
    ID = 0x7E
    DESCRIPTION = "SITL harness: exercises every driver (no mission logic)"

    RATE = TelemetrySpec(1, TlmType.F64, "rad/s", "gyro rate magnitude")
    FIELD = TelemetrySpec(2, TlmType.F64, "T", "magnetometer field magnitude")
    WHEEL_SPEED_SUM = TelemetrySpec(3, TlmType.F64, "rad/s", "sum of |wheel speed|")
    SOC = TelemetrySpec(4, TlmType.F64, "%", "battery state of charge")
    VALVE_PRESSURE = TelemetrySpec(5, TlmType.F64, "Pa", "drag device pressure")
    POSE_LOCK = TelemetrySpec(6, TlmType.U64, "", "vision pose lock")
    NOZZLE_TEMP = TelemetrySpec(7, TlmType.F64, "K", "nozzle chip temperature")

    def __init__(self, core: FlightCore, drivers: DeviceSet) -> None:
        super().__init__(core.services)
        self.d = drivers
        self.frame = 0
        for w in drivers.wheels:
            w.set_torque_nm(0.0)

    def step(self) -> None:
        """One frame: fast devices every frame, the others once a second."""
        d = self.d
        imu = d.imu.read()
        if imu.valid:
            self.set_tlm(self.RATE, float((imu.w_B_radps**2).sum() ** 0.5))
            self.set_tlm(self.FIELD, float((imu.b_B_t**2).sum() ** 0.5))
        speeds = [w.read_telemetry().speed_radps for w in d.wheels]
        self.set_tlm(self.WHEEL_SPEED_SUM, float(sum(abs(s) for s in speeds)))
        if self.frame % 50 == 0:
            bat = d.battery.read_telemetry()
            if bat.valid:
                self.set_tlm(self.SOC, 100.0 * float(bat.state_of_charge))
            valve = d.valve.read_telemetry()
            if valve.valid:
                self.set_tlm(self.VALVE_PRESSURE, float(valve.pressure_pa))
            pose = d.vision.read_pose()
            self.set_tlm(self.POSE_LOCK, int(pose.valid and pose.target_seen))
            noz = d.nozzle.read_telemetry()
            if noz.valid:
                self.set_tlm(self.NOZZLE_TEMP, float(noz.temperature_k))
            d.magnetorquer.read_telemetry()
            d.radio.receive_packets()
        self.frame += 1


@dataclass
class FlightHandle:
    """One flight instance as the runner drives it."""

    module_id: int
    core: FlightCore
    clock: SimulatedClock
    kind: str  # "fsw.flight" or "harness"
    obj: Any  # the FlightModule (or the harness probe)

    def __post_init__(self) -> None:
        # bound once (every frame of every module comes through here); for the flight
        # composition root, whose ``run_frame`` is ``core.run_frame`` is
        # ``scheduler.run_frame`` (plain delegations), the scheduler's directly
        self._scheduler = self.core.scheduler
        self._run = self.obj.run_frame if hasattr(self.obj, "run_frame") else self.core.run_frame
        from fsw.core.executive import FlightCore
        from fsw.flight.module import FlightModule

        if (
            type(self.obj) is FlightModule
            and "run_frame" not in vars(self.obj)
            and type(self.core).run_frame is FlightCore.run_frame
            and self.obj.core is self.core
        ):
            self._run = self._scheduler.run_frame
        # the scheduler's own lock-step step (same calls as ``run_frame`` below) when
        # the handle would call the scheduler's ``run_frame`` on its own clock
        self._lockstep = (
            self._run == self._scheduler.run_frame and self._scheduler.clock is self.clock
        )

    def run_frame(self) -> None:
        """Advance the clock to the next frame and run it (lock-step)."""
        if self._lockstep:
            self._scheduler.run_next_frame()
            return
        clock = self.clock
        t = self._scheduler.next_frame_ns
        if t > clock.now_ns():
            clock.advance_to(t)
        self._run()

    @property
    def mode(self) -> str:
        m = self.core.modes.mode
        if type(m) is Mode:  # a StrEnum: ``str`` is its value (without enum's descriptor)
            return str(m)
        return str(m.value)


def flight_root() -> Callable[..., Any] | None:
    """``fsw.flight.build_module`` when the flight composition root exists, else None."""
    try:
        mod = importlib.import_module("fsw.flight")
    except ModuleNotFoundError as error:
        if error.name in ("fsw.flight",):
            return None
        raise
    return getattr(mod, "build_module", None)


def make_module(
    module_id: int,
    rig: InMemoryRig,
    key: bytes,
    params: dict[str, Any] | None = None,
    use_flight: bool = True,
) -> FlightHandle:
    """Module ``module_id`` on ``rig`` (see the module docstring): every device the rig
    emulates on its in-memory wire (the optional ones, gripper and load pin, configured
    when the rig has them); ``params``: flight parameter values to set after boot
    (``component.NAME`` → value)."""
    clock = SimulatedClock()
    build = flight_root() if use_flight else None
    if build is not None:
        from fsw.flight.config import FlightConfig

        optional = {n: {"bus": "memory"} for n, s in DEVICES.items() if s.optional and rig.has(n)}
        config = FlightConfig.model_validate({"core": {"module_id": module_id},
                                              "devices": optional})  # fmt: skip
        fm = build(config, transports=rig.host_transports(), clock=clock, key=key)
        for name, value in (params or {}).items():
            fm.core.parameters.set(name, value)
        return FlightHandle(module_id, fm.core, clock, "fsw.flight", fm)
    core = FlightCore({"module_id": module_id}, clock=clock)
    drivers = rig.drivers(clock=lambda: clock.now_ns() * 1e-9)
    probe = core.add_component(DriverProbe(core, drivers))
    core.scheduler.add_task("sitl_probe", probe.step, "fast")
    core.start()
    return FlightHandle(module_id, core, clock, "harness", probe)
