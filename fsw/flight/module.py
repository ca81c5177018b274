"""The flight composition root: drivers, packet link, FlightCore and apps of one module.

``build_module(config, transports=None, clock=None, key=None) -> FlightModule``. The only
place in ``fsw`` that imports ``drivers`` (DESIGN.md). Devices come from the device
registry (``drivers.registry.DEVICES``), apps from the app registry
(``fsw.flight.apps.APPS``), the app set and each device's placement from the flight
configuration. With ``transports`` (device instance name → ``hal`` transport endpoint)
those endpoints are used instead of opening ports: the SITL passes the in-memory wires of
``sim.devices.rig.InMemoryRig`` (``memory_transports``). Names: :func:`device_names`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from drivers.link import LinkPolicy
from drivers.packet_link import RadioPacketLink
from drivers.registry import DEVICES, MEMORY, build_drivers, instance_names
from fsw.core.clock import Clock, SimulatedClock
from fsw.core.component import Component, global_id
from fsw.core.executive import CORE_COMPONENTS, FlightCore
from fsw.core.modes import Mode
from fsw.flight.apps import APPS, build_apps
from fsw.flight.config import FlightConfig


def device_names() -> tuple[str, ...]:
    """Every device wire endpoint name of the registry (``wheel0`` … for the wheels)."""
    return instance_names()


def memory_transports(rig: Any) -> dict[str, Any]:
    """The ``transports`` mapping for an in-memory rig (duck-typed, e.g.
    ``sim.devices.rig.InMemoryRig``, whose ``host_transports()`` maps each device it
    emulates to the host side of its wire). Do not also call ``rig.drivers()``."""
    return dict(rig.host_transports())


def components() -> tuple[type[Component], ...]:
    """The full declared component set of a module (core + every registered app), for
    the dictionary."""
    return (*CORE_COMPONENTS, *(spec.component for spec in APPS.values()))


def critical_opcodes() -> frozenset[int]:
    """Opcodes the link accepts only after an arm (TC[8,200]): every command declared
    ``critical`` (e.g. disposal.INFLATE), the same set the dictionary marks for the ground."""
    return frozenset(
        global_id(cls.ID, spec.local_id)
        for cls in components()
        for spec in cls.COMMANDS.values()
        if spec.critical
    )


@dataclass
class FlightModule:
    """One built module: ``core``, its ``apps`` by name, ``devices`` (drivers), ``link``."""

    config: FlightConfig
    core: FlightCore
    apps: dict[str, Component]
    devices: Mapping[str, Any]
    link: RadioPacketLink | None
    transports: dict[str, Any] = field(default_factory=dict)

    @property
    def module_id(self) -> int:
        return self.config.core.module_id

    @property
    def mode(self) -> Mode:
        """Current mission mode."""
        return self.core.modes.mode

    @property
    def next_frame_ns(self) -> int:
        """Nominal start of the next frame, ns (flight clock)."""
        return self.core.scheduler.next_frame_ns

    def run_frame(self) -> int:
        """Run the frame that is due (see ``Scheduler.run_frame``); returns its index."""
        return self.core.run_frame()

    def step(self) -> int:
        """Lock-step on a ``SimulatedClock``: advance to the next frame and run it."""
        clock = self.core.clock
        if not isinstance(clock, SimulatedClock):
            raise ValueError("FlightModule.step needs a SimulatedClock; use run_frame()")
        clock.advance_to(max(clock.now_ns(), self.core.scheduler.next_frame_ns))
        return self.core.run_frame()

    def telemetry(self) -> dict[str, Any]:
        """``{channel name: latest value}`` of every channel."""
        return self.core.telemetry.snapshot()

    def report(self) -> dict[str, Any]:
        """Plain-data state of the module for operators and bench checks: ``telemetry``
        (latest value of every channel), ``devices`` (each driver's link health counters;
        wheels also their last speed [rad/s] and its time [s, flight clock]) and
        ``events`` (the event log: time [s], component, name, text)."""
        devices: dict[str, Any] = {}
        for name, driver in self.devices.items():
            if driver is None:
                continue
            units = driver if isinstance(driver, tuple) else (driver,)
            for instance, unit in zip(DEVICES[name].instances, units, strict=True):
                entry: dict[str, Any] = {"health": _health_dict(unit.health)}
                if hasattr(unit, "last_telemetry"):  # the wheels
                    last = unit.last_telemetry
                    entry["last_speed_radps"] = None if last is None else last.speed_radps
                    entry["last_t_s"] = None if last is None else last.t_s
                devices[instance] = entry
        return {
            "telemetry": self.telemetry(),
            "devices": devices,
            "events": [
                {"t_s": e.t_ns * 1e-9, "component": e.component, "name": e.name, "text": e.text}
                for e in self.core.events.records()
            ],
        }

    def close(self) -> None:
        """Close the transports this module opened itself."""
        for t in self.transports.values():
            with contextlib.suppress(OSError):
                t.close()


def _health_dict(health: Any) -> dict[str, Any]:
    """A driver's ``hal.health.DeviceHealth`` as plain data (enums by value)."""
    out = dataclasses.asdict(health)
    return {k: v.value if isinstance(v, enum.Enum) else v for k, v in out.items()}


def _open_transports(config: FlightConfig, given: Mapping[str, Any]) -> dict[str, Any]:
    """Transport endpoint of every configured device (opening real ports if needed)."""
    from drivers.transports.can_bus import PythonCanBus
    from drivers.transports.serial_port import SerialByteStream

    names = instance_names()
    unknown = sorted(set(given) - set(names))
    if unknown:
        raise ValueError(f"transports: unknown device name(s) {unknown}; expected {names}")
    configs = config.devices.configs()
    out: dict[str, Any] = {}
    for kind, spec in DEVICES.items():
        dev = configs.get(kind)
        for name in spec.instances:
            if name in given:
                out[name] = given[name]
                continue
            if dev is None:
                continue
            if dev.where == MEMORY:
                if spec.optional:
                    continue
                raise ValueError(
                    f"devices.{kind}: transport 'memory' but no endpoint given for {name!r} "
                    "in transports"
                )
            if spec.serial:
                port = config.serial[dev.where]
                out[name] = SerialByteStream.open(port.url, port.baudrate)
            else:  # one socket per driver: its own kernel filters (drivers.link.CanLink)
                out[name] = PythonCanBus.open(config.can[dev.where])
    return out


def _key(config: FlightConfig, key: bytes | None) -> bytes:
    from drivers.ccsds.keys import load_key

    if key is not None:
        return key
    return load_key(config.core.module_id, key_file=config.keys.key_file)


def build_module(
    config: FlightConfig,
    transports: Mapping[str, Any] | None = None,
    clock: Clock | None = None,
    key: bytes | None = None,
    start: bool = True,
) -> FlightModule:
    """Build one module: drivers on ``transports`` (or opened from ``config``), the packet
    link (``key``: HMAC key, default from ``config.keys`` / the environment), FlightCore
    on ``clock`` (default a SimulatedClock at 0), every app, scheduled; ``start`` boots the
    core (parameters, limits, frame epoch = now)."""
    clock = SimulatedClock() if clock is None else clock
    opened = _open_transports(config, transports or {})
    mine = {k: v for k, v in opened.items() if not transports or k not in transports}

    def now_s() -> float:
        return clock.now_ns() * 1e-9

    lk = config.link
    policy = LinkPolicy(lk.timeout_s, lk.retries, lk.not_responding_after, lk.max_reads)
    configs: dict[str, Any] = config.devices.configs()
    for kind, spec in DEVICES.items():  # an optional device wired in but not configured
        if configs.get(kind) is None and all(i in opened for i in spec.instances):
            configs[kind] = spec.default_config()
    dev = build_drivers(configs, opened, now_s, policy)

    module_id = config.core.module_id
    link = RadioPacketLink(dev["radio"], module_id, _key(config, key), critical_opcodes())
    core = FlightCore(config.core, clock)
    names = config.apps.selected()
    apps = build_apps(core, dev, link, names, {n: config.apps.group_of(n) for n in names})
    module = FlightModule(config, core, apps, dev, link, mine)
    if start:
        core.start()
    return module
