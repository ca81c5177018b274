"""The flight composition root: drivers, packet link, FlightCore and apps of one module.

``build_module(config, transports=None, clock=None, key=None) -> FlightModule``. The only
place in ``fsw`` that imports ``drivers`` (DESIGN.md). With ``transports`` (device name →
``hal`` transport endpoint) those endpoints are used instead of opening ports: the SITL
passes the in-memory pipes of ``sim.devices.rig.InMemoryRig``. Device names:
:data:`DEVICE_NAMES` (the rig's ten plus the optional ``gripper`` and ``tether``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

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
from drivers.packet_link import LinkSecurity, RadioPacketLink
from drivers.payload_devices import GripperDriver, TetherSensorDriver
from fsw.apps import (
    COMPONENTS,
    Adcs,
    CaptureSequencer,
    Comms,
    Disposal,
    Power,
    Propulsion,
    Swarm,
)
from fsw.apps import Mapping as MappingApp
from fsw.apps.comms import link_opcodes
from fsw.apps.swarm import CrosslinkSecurity
from fsw.core.clock import Clock, SimulatedClock
from fsw.core.component import Component, global_id
from fsw.core.executive import CORE_COMPONENTS, FlightCore
from fsw.core.modes import Mode
from fsw.flight.config import MEMORY, FlightConfig

DEVICE_NAMES = (
    "vision", "radio", "wheel0", "wheel1", "wheel2", "battery", "valve", "nozzle", "imu",
    "magnetorquer", "gripper", "tether",
)  # fmt: skip
OPTIONAL_DEVICES = ("gripper", "tether")


#: CAN devices of an in-memory rig: one hub node per driver
RIG_CAN_DEVICES = (
    "wheel0", "wheel1", "wheel2", "battery", "valve", "nozzle", "imu", "magnetorquer",
)  # fmt: skip


def memory_transports(rig: Any) -> dict[str, Any]:
    """The ``transports`` mapping for an in-memory rig (duck-typed, e.g.
    ``sim.devices.rig.InMemoryRig``: ``vision_stream``, ``radio_stream``, ``hub``; a true
    ``has_gripper`` / ``has_tether`` when its hub carries those emulators): one CAN hub node
    per driver, named ``obc-<device>``. Do not also call ``rig.drivers()``."""
    out: dict[str, Any] = {"vision": rig.vision_stream, "radio": rig.radio_stream}
    for name in RIG_CAN_DEVICES:
        out[name] = rig.hub.node(f"obc-{name}")
    for name in OPTIONAL_DEVICES:
        if getattr(rig, f"has_{name}", False):
            out[name] = rig.hub.node(f"obc-{name}")
    return out


def components() -> tuple[type[Component], ...]:
    """The full declared component set of a module (core + apps), for the dictionary."""
    return (*CORE_COMPONENTS, *COMPONENTS)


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
    devices: dict[str, Any]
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
            if isinstance(driver, tuple):  # the three wheels
                for i, wheel in enumerate(driver):
                    last = wheel.last_telemetry
                    devices[f"wheel{i}"] = {
                        "health": _health_dict(wheel.health),
                        "last_speed_radps": None if last is None else last.speed_radps,
                        "last_t_s": None if last is None else last.t_s,
                    }
            else:
                devices[name] = {"health": _health_dict(driver.health)}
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

    unknown = sorted(set(given) - set(DEVICE_NAMES))
    if unknown:
        raise ValueError(f"transports: unknown device name(s) {unknown}; expected {DEVICE_NAMES}")
    d = config.devices
    table: dict[str, Any] = {
        "vision": d.vision, "radio": d.radio, "battery": d.battery, "valve": d.valve,
        "nozzle": d.nozzle, "imu": d.imu, "magnetorquer": d.magnetorquer,
        "wheel0": d.wheels, "wheel1": d.wheels, "wheel2": d.wheels,
        "gripper": d.gripper, "tether": d.tether,
    }  # fmt: skip
    out: dict[str, Any] = {}
    for name, dev in table.items():
        if name in given:
            out[name] = given[name]
            continue
        if dev is None:
            continue
        where = getattr(dev, "port", None) or dev.bus
        if where == MEMORY:
            if name in OPTIONAL_DEVICES:
                continue
            raise ValueError(
                f"devices.{name.rstrip('012') if name.startswith('wheel') else name}: "
                f"transport 'memory' but no endpoint given for {name!r} in transports"
            )
        if hasattr(dev, "port"):
            port = config.serial[dev.port]
            out[name] = SerialByteStream.open(port.url, port.baudrate)
        else:  # one socket per driver: its own kernel filters (drivers.link.CanLink)
            out[name] = PythonCanBus.open(config.can[dev.bus])
    return out


def _key(config: FlightConfig, key: bytes | None) -> bytes:
    from drivers.ccsds.keys import load_key

    if key is not None:
        return key
    return load_key(config.core.module_id, key_file=config.keys.key_file)


def _swarm_security(config: FlightConfig, swarm_key: bytes | None) -> CrosslinkSecurity | None:
    """The crosslink's key (given, or ``[keys] swarm_key_file``) and persisted window."""
    from drivers.ccsds.keys import read_key_file
    from drivers.ccsds.link_state import JsonSlotStore

    k = config.keys
    if swarm_key is None and k.swarm_key_file is not None:
        swarm_key = read_key_file(k.swarm_key_file)
    if swarm_key is None:
        return None
    store = None if k.state_file is None else JsonSlotStore(f"{k.state_file}.swarm")
    return CrosslinkSecurity(swarm_key, store)


def build_module(
    config: FlightConfig,
    transports: Mapping[str, Any] | None = None,
    clock: Clock | None = None,
    key: bytes | None = None,
    start: bool = True,
    swarm_key: bytes | None = None,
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
    d = config.devices
    dev: dict[str, Any] = {
        "vision": VisionDriver(opened["vision"], now_s, policy),
        "radio": RadioDriver(opened["radio"], now_s, policy),
        "wheels": tuple(
            ReactionWheelDriver(
                opened[f"wheel{i}"],
                d.wheels.nodes[i],
                now_s,
                policy,
                max_speed_radps=d.wheels.max_speed_radps,
                max_torque_nm=d.wheels.max_torque_nm,
            )
            for i in range(3)
        ),
        "battery": BatteryDriver(opened["battery"], d.battery.node, now_s, policy),
        "valve": ValveDriver(opened["valve"], d.valve.node, now_s, policy),
        "nozzle": NozzleDriver(opened["nozzle"], d.nozzle.node, now_s, policy),
        "imu": ImuDriver(opened["imu"], d.imu.node, now_s, policy),
        "magnetorquer": MagnetorquerDriver(
            opened["magnetorquer"],
            d.magnetorquer.node,
            now_s,
            policy,
            am2_per_a=d.magnetorquer.am2_per_a,
            max_dipole_am2=d.magnetorquer.max_dipole_am2,
        ),
        "gripper": None,
        "tether": None,
    }
    if "gripper" in opened:
        node = d.gripper.node if d.gripper else 0
        dev["gripper"] = GripperDriver(opened["gripper"], node, now_s, policy)
    if "tether" in opened:
        node = d.tether.node if d.tether else 0
        dev["tether"] = TetherSensorDriver(opened["tether"], node, now_s, policy)

    module_id = config.core.module_id
    security = LinkSecurity(config.keys.state_file, *link_opcodes())
    link = RadioPacketLink(
        dev["radio"], module_id, _key(config, key), critical_opcodes(), security=security
    )
    core = FlightCore(config.core, clock)
    swarm = Swarm(core, link, _swarm_security(config, swarm_key))
    mapping = MappingApp(core, dev["vision"], link)
    apps: dict[str, Component] = {
        "comms": Comms(core, link),
        "mapping": mapping,
        "capture": CaptureSequencer(core, swarm, dev["tether"], dev["gripper"], mapping.coverage),
        "adcs": Adcs(core, dev["imu"], dev["wheels"], dev["magnetorquer"]),
        "propulsion": Propulsion(core, dev["nozzle"]),
        "swarm": swarm,
        "power": Power(core, dev["battery"]),
        "disposal": Disposal(core, dev["valve"], link),
    }
    groups = config.apps.model_dump()
    for priority, (name, app) in enumerate(apps.items()):
        core.add_component(app)
        step = app.step  # type: ignore[attr-defined]
        core.scheduler.add_task(name, step, groups[name], priority=10 * priority, restart="always")
    module = FlightModule(config, core, apps, dev, link, mine)
    if start:
        core.start()
    return module
