"""A whole module's devices on in-memory transports: emulators, endpoints and drivers,
built from the device registry (``drivers.registry.DEVICES``).

For the SITL and for tests: ``InMemoryRig(plant)`` builds the emulator of every required
device of the registry (and of the optional ones named in ``optional``) on its own wire:
each serial device on a stream pair, each CAN device as a node of one in-memory CAN bus
(each driver with its own node and filters, like one socket per driver on socketcan).
``rig.host_transports()`` gives the host side of every wire by device instance name (the
``transports`` of ``fsw.flight.build_module``); ``rig.drivers(clock)`` the drivers that
talk to them, by device name. Everything is synchronous: a driver call returns with the
emulator's answer, no threads, no sleeping. Around each plant step call
``rig.prepare(dt)`` before and ``rig.advance()`` after, so actuator outputs follow the
device dynamics.

Emulators by device name: ``rig.devices["imu"]`` or ``rig.imu`` (a tuple for a
multi-unit kind: ``rig.wheels``); endpoints by instance name: ``rig.endpoints["wheel1"]``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from drivers.link import LinkPolicy
from drivers.registry import DEVICES, DeviceSet, DeviceSpec, build_drivers
from drivers.transports import MemoryByteStream, MemoryCanHub, stream_pair
from sim.devices.base import Emulator
from sim.devices.catalog import make_emulator, make_endpoint
from sim.devices.faults import FaultConfig
from sim.devices.plant import Plant


def rig_specs(optional: tuple[str, ...] = ()) -> list[DeviceSpec]:
    """The registry's required devices and the optional ones named (ValueError if a name
    is no optional device)."""
    bad = sorted(n for n in optional if n not in DEVICES or not DEVICES[n].optional)
    if bad:
        opt = [n for n, s in DEVICES.items() if s.optional]
        raise ValueError(f"optional devices {bad}: not optional devices of the registry {opt}")
    return [s for s in DEVICES.values() if not s.optional or s.name in optional]


class InMemoryRig:
    """Emulators of one module wired to in-memory transports (see the module docstring).

    ``faults``: per-device ``FaultConfig`` keyed by a device instance name of this rig.
    """

    def __init__(
        self,
        plant: Plant,
        faults: dict[str, FaultConfig] | None = None,
        optional: tuple[str, ...] = (),
    ) -> None:
        self.specs = rig_specs(optional)
        names = tuple(i for s in self.specs for i in s.instances)
        faults = dict(faults or {})
        unknown = sorted(set(faults) - set(names))
        if unknown:
            raise ValueError(f"faults: unknown device name(s) {unknown}; expected {names}")
        self.plant = plant
        self.hub = MemoryCanHub(clock=plant.t_s)
        self.devices: dict[str, Any] = {}
        self.endpoints: dict[str, Any] = {}
        self.emulators: list[Emulator] = []
        self._streams: dict[str, MemoryByteStream] = {}
        for spec in self.specs:
            units = []
            config = spec.default_config()
            for unit, name in enumerate(spec.instances):
                emu = make_emulator(spec, plant, unit, config.node_of(unit))
                wire: Any
                if spec.serial:
                    self._streams[name], wire = stream_pair()
                else:
                    wire = self.hub.node(name)
                self.endpoints[name] = make_endpoint(spec, wire, emu, faults.get(name)).attach()
                units.append(emu)
                self.emulators.append(emu)
            self.devices[spec.name] = units[0] if spec.units == 1 else tuple(units)

    def __getattr__(self, name: str) -> Any:
        devices = self.__dict__.get("devices", {})
        if name in devices:
            return devices[name]
        raise AttributeError(f"InMemoryRig has no attribute or device {name!r}")

    @property
    def can_endpoints(self) -> dict[str, Any]:
        """Endpoints of the CAN devices, by instance name."""
        serial = set(self._streams)
        return {k: v for k, v in self.endpoints.items() if k not in serial}

    def has(self, name: str) -> bool:
        """True if this rig emulates device ``name``."""
        return name in self.devices

    def prepare(self, dt_s: float) -> None:
        """Actuator outputs for the coming plant step (call before it)."""
        for e in self.emulators:
            e.prepare(dt_s)

    def advance(self) -> None:
        """Bring every device model up to plant time (call after each plant step)."""
        for e in self.emulators:
            e.advance()

    def host_transports(self) -> dict[str, Any]:
        """Host side of every wire, by device instance name: the serial streams and a new
        node of the CAN bus per CAN device (``obc-<name>``: one per driver, as one socket
        per driver on socketcan). Call once per set of drivers."""
        out: dict[str, Any] = {}
        for spec in self.specs:
            for name in spec.instances:
                out[name] = self._streams[name] if spec.serial else self.hub.node(f"obc-{name}")
        return out

    def drivers(
        self, clock: Callable[[], float] | None = None, policy: LinkPolicy | None = None
    ) -> DeviceSet:
        """Drivers for this rig by device name (``clock``: flight clock, default the
        plant's time), each device with its default configuration."""
        configs = {s.name: s.default_config() for s in self.specs}
        return build_drivers(configs, self.host_transports(), clock or self.plant.t_s, policy)


__all__ = ["InMemoryRig", "MemoryByteStream", "rig_specs"]
