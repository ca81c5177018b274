"""A whole module's devices on in-memory transports: emulators, endpoints and drivers.

For the SITL and for tests: ``InMemoryRig(plant)`` builds every emulator on its own wire
(vision and radio on a stream pair each, the rest as nodes of one in-memory CAN bus, each
driver with its own node and filters, like one socket per driver on socketcan), and
``rig.drivers(clock)`` gives the drivers that talk to them. Everything is synchronous: a
driver call returns with the emulator's answer, no threads, no sleeping. Around each
plant step call ``rig.prepare(dt)`` before and ``rig.advance()`` after, so actuator
outputs follow the device dynamics.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from drivers.devices import (
    BatteryDriver,
    ImuDriver,
    MagnetorquerDriver,
    NozzleDriver,
    RadioDriver,
    ReactionWheelDriver,
    ValveDriver,
    VisionDriver,
)
from drivers.link import LinkPolicy
from drivers.transports import MemoryByteStream, MemoryCanHub, stream_pair
from sim.devices.base import Emulator
from sim.devices.battery import BatteryEmulator
from sim.devices.endpoints import CanEndpoint, CobsEndpoint, KissEndpoint
from sim.devices.faults import FaultConfig
from sim.devices.imu import ImuEmulator
from sim.devices.magnetorquer import MagnetorquerEmulator
from sim.devices.nozzle import NozzleEmulator
from sim.devices.plant import Plant
from sim.devices.radio import RadioEmulator
from sim.devices.valve import ValveEmulator
from sim.devices.vision import VisionEmulator
from sim.devices.wheel import WheelEmulator

DEVICE_NAMES = (
    "vision", "radio", "wheel0", "wheel1", "wheel2", "battery", "valve", "nozzle", "imu",
    "magnetorquer",
)  # fmt: skip


@dataclass
class ModuleDrivers:
    """One module's drivers."""

    vision: VisionDriver
    radio: RadioDriver
    wheels: tuple[ReactionWheelDriver, ReactionWheelDriver, ReactionWheelDriver]
    battery: BatteryDriver
    valve: ValveDriver
    nozzle: NozzleDriver
    imu: ImuDriver
    magnetorquer: MagnetorquerDriver


class InMemoryRig:
    """Emulators of one module wired to in-memory transports.

    ``faults``: per-device ``FaultConfig`` keyed by a name of ``DEVICE_NAMES``.
    """

    def __init__(self, plant: Plant, faults: dict[str, FaultConfig] | None = None) -> None:
        faults = dict(faults or {})
        unknown = sorted(set(faults) - set(DEVICE_NAMES))
        if unknown:
            raise ValueError(f"faults: unknown device name(s) {unknown}; expected {DEVICE_NAMES}")
        self.plant = plant
        self.hub = MemoryCanHub(clock=plant.t_s)
        self.vision = VisionEmulator(plant)
        self.radio = RadioEmulator(plant)
        self.wheels = tuple(WheelEmulator(plant, i) for i in range(3))
        self.battery = BatteryEmulator(plant)
        self.valve = ValveEmulator(plant)
        self.nozzle = NozzleEmulator(plant)
        self.imu = ImuEmulator(plant)
        self.magnetorquer = MagnetorquerEmulator(plant)
        self.vision_stream, dev = stream_pair()
        self.vision_endpoint = CobsEndpoint(dev, self.vision, faults.get("vision")).attach()
        self.radio_stream, dev = stream_pair()
        self.radio_endpoint = KissEndpoint(dev, self.radio, faults.get("radio")).attach()
        can_devices: dict[str, Emulator] = {
            "wheel0": self.wheels[0], "wheel1": self.wheels[1], "wheel2": self.wheels[2],
            "battery": self.battery, "valve": self.valve, "nozzle": self.nozzle,
            "imu": self.imu, "magnetorquer": self.magnetorquer,
        }  # fmt: skip
        self.can_endpoints = {
            name: CanEndpoint(self.hub.node(name), emu, faults.get(name)).attach()  # type: ignore[arg-type]
            for name, emu in can_devices.items()
        }
        self.emulators: list[Emulator] = [self.vision, self.radio, *can_devices.values()]

    def prepare(self, dt_s: float) -> None:
        """Actuator outputs for the coming plant step (call before it)."""
        for e in self.emulators:
            e.prepare(dt_s)

    def advance(self) -> None:
        """Bring every device model up to plant time (call after each plant step)."""
        for e in self.emulators:
            e.advance()

    def drivers(
        self, clock: Callable[[], float] | None = None, policy: LinkPolicy | None = None
    ) -> ModuleDrivers:
        """Drivers for this rig (``clock``: flight clock, default the plant's time)."""
        clock = clock or self.plant.t_s
        node = self.hub.node
        wheels = tuple(
            ReactionWheelDriver(node(f"obc-wheel{i}"), i, clock, policy) for i in range(3)
        )
        return ModuleDrivers(
            vision=VisionDriver(self.vision_stream, clock, policy),
            radio=RadioDriver(self.radio_stream, clock, policy),
            wheels=wheels,  # type: ignore[arg-type]
            battery=BatteryDriver(node("obc-battery"), 0, clock, policy),
            valve=ValveDriver(node("obc-valve"), 0, clock, policy),
            nozzle=NozzleDriver(node("obc-nozzle"), 0, clock, policy),
            imu=ImuDriver(node("obc-imu"), 0, clock, policy),
            magnetorquer=MagnetorquerDriver(node("obc-mtq"), 0, clock, policy),
        )


__all__ = ["DEVICE_NAMES", "InMemoryRig", "MemoryByteStream", "ModuleDrivers"]
