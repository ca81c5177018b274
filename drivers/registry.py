"""The device registry: every device of a module declared once.

One :class:`DeviceSpec` per device kind: its name (the ``[devices.<name>]`` section of the
flight configuration and the handle the apps get it by), the ``hal`` interface it
implements, its driver, the wire it speaks (``cobs`` / ``kiss`` on a serial port, ``can``
with the messages of a DBC file), its configuration fields (a pydantic model: the
transport, the CAN node and the driver's own options), and the emulator that answers it
in simulation, named as ``"module:attribute"`` so that this module, which flight code
imports, never imports ``sim`` (the simulator binds the name, ``sim.devices.catalog``).

Every composition root is built from :data:`DEVICES`: the flight main
(``fsw.flight.module``: configuration, transports, drivers), the in-memory rig of the
SITL and the tests (``sim.devices.rig``), the HIL bench (``sim.bench``). Adding a device
is adding one entry here (``docs/guides/add-a-device.md``); :func:`register_device` does it
from outside this file (a mission's own package, a test).

Instances: a kind with ``units`` > 1 (the three reaction wheels) has one wire endpoint and
one driver per unit, named ``<unit_prefix><i>`` (``wheel0`` … ``wheel2``); the apps get
the drivers as a tuple under the kind's name (``devices.wheels``).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from drivers.can.codec import CanCodec, default_codec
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
from drivers.link import Clock, LinkPolicy
from drivers.payload_devices import GripperDriver, TetherSensorDriver, payload_codec
from hal.devices import (
    Battery,
    Imu,
    InflatableValve,
    Magnetorquers,
    NozzleChip,
    ReactionWheel,
    UhfRadio,
    VisionBoard,
)
from hal.gripper import Gripper
from hal.tether import TetherSensor

#: a device whose transport the caller injects (SITL, tests) instead of a real port
MEMORY = "memory"

Wire = Literal["cobs", "kiss", "can"]
SERIAL_WIRES = ("cobs", "kiss")


# --------------------------------------------------------------------- configuration fields
class DeviceConfig(BaseModel):
    """Base of a device's ``[devices.<name>]`` fields. Fields other than the transport
    (``port`` / ``bus``) and the node(s) are passed to the driver as keyword arguments."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    #: fields that place the device, not options of its driver
    PLACEMENT: ClassVar[tuple[str, ...]] = ("port", "bus", "node", "nodes")

    @property
    def where(self) -> str:
        """The ``[serial.*]`` / ``[can.*]`` name, or ``memory``."""
        raise NotImplementedError

    def node_of(self, unit: int) -> int:
        """CAN node of unit ``unit`` (serial devices: 0)."""
        return 0

    def driver_options(self) -> dict[str, Any]:
        """The driver's own keyword arguments (every non-placement field)."""
        return {k: v for k, v in self.model_dump().items() if k not in self.PLACEMENT}


class SerialDevice(DeviceConfig):
    """A device on a UART."""

    port: str = Field(default=MEMORY, description="a [serial.*] name or 'memory'")

    @property
    def where(self) -> str:
        return self.port


class CanDevice(DeviceConfig):
    """A device on a CAN bus: the bus and the low 4 bits of its identifiers."""

    bus: str = Field(default=MEMORY, description="a [can.*] name or 'memory'")
    node: int = Field(default=0, ge=0, le=15, description="CAN node (low 4 identifier bits)")

    @property
    def where(self) -> str:
        return self.bus

    def node_of(self, unit: int) -> int:
        return self.node


class WheelsDevice(DeviceConfig):
    """The three reaction wheels (body x, y, z) and the driver's setpoint limits."""

    bus: str = Field(default=MEMORY, description="a [can.*] name or 'memory'")
    nodes: tuple[int, int, int] = Field(default=(0, 1, 2), description="CAN node per axis")
    max_speed_radps: float = Field(default=600.0, gt=0.0, description="speed limit [rad/s]")
    max_torque_nm: float = Field(default=0.002, gt=0.0, description="torque limit [N·m]")

    @property
    def where(self) -> str:
        return self.bus

    def node_of(self, unit: int) -> int:
        return self.nodes[unit]

    @model_validator(mode="after")
    def _distinct(self) -> WheelsDevice:
        if len(set(self.nodes)) != 3 or not all(0 <= n <= 15 for n in self.nodes):
            raise ValueError(f"nodes = {list(self.nodes)}: expected three distinct nodes 0..15")
        return self


class MagnetorquerDevice(CanDevice):
    """Magnetorquer rods: coil constant and dipole limit."""

    am2_per_a: float = Field(default=0.8, gt=0.0, description="coil constant [A·m²/A]")
    max_dipole_am2: float = Field(default=0.2, gt=0.0, description="dipole limit [A·m²]")


# --------------------------------------------------------------------------- the registry
@dataclass(frozen=True)
class DeviceSpec:
    """One device kind (see the module docstring).

    ``emulator``: ``"module:attribute"`` of the simulator's emulator, called as
    ``factory(plant)`` (``factory(plant, unit)`` when ``units`` > 1); ``codec``: the CAN
    codec of its DBC (CAN devices); ``optional``: absent unless configured (flight) or
    asked for (rig); ``sitl_only``: its emulator needs the SITL plant (contact, tether),
    so the HIL bench cannot serve it; ``defaults``: ``(field, value)`` pairs of its
    default configuration (e.g. ``(("node", 1),)`` for a second device of a kind).
    """

    name: str
    hal: type
    driver: type
    wire: Wire
    config: type[DeviceConfig]
    emulator: str
    description: str
    codec: Callable[[], CanCodec] | None = None
    units: int = 1
    unit_prefix: str = ""
    optional: bool = False
    sitl_only: bool = False
    defaults: tuple[tuple[str, Any], ...] = ()

    @property
    def serial(self) -> bool:
        """On a UART (else on CAN)."""
        return self.wire in SERIAL_WIRES

    @property
    def instances(self) -> tuple[str, ...]:
        """Names of its wire endpoints (``wheel0`` … for a multi-unit kind)."""
        if self.units == 1:
            return (self.name,)
        return tuple(f"{self.unit_prefix}{i}" for i in range(self.units))

    def default_config(self) -> DeviceConfig:
        """Its configuration on an injected ('memory') transport, default options."""
        return self.config(**dict(self.defaults))

    def make_driver(
        self,
        transport: Any,
        config: DeviceConfig,
        unit: int,
        clock: Clock,
        policy: LinkPolicy | None,
    ) -> Any:
        """The driver of unit ``unit`` on ``transport`` (serial: ``driver(stream, clock,
        policy)``; CAN: ``driver(bus, node, clock, policy, **options)``)."""
        if self.serial:
            return self.driver(transport, clock, policy, **config.driver_options())
        return self.driver(
            transport, config.node_of(unit), clock, policy, **config.driver_options()
        )


DEVICES: dict[str, DeviceSpec] = {}


def register_device(spec: DeviceSpec) -> DeviceSpec:
    """Add ``spec`` to :data:`DEVICES` (ValueError if its name or an instance name is taken,
    or a configuration field is no keyword of its driver)."""
    taken = {i for s in DEVICES.values() for i in (s.name, *s.instances)}
    clash = sorted({spec.name, *spec.instances} & taken)
    if clash:
        raise ValueError(f"device {spec.name!r}: name(s) {clash} already registered")
    if spec.wire == "can" and spec.codec is None:
        raise ValueError(f"device {spec.name!r}: a CAN device needs its codec (DBC)")
    params = inspect.signature(spec.driver).parameters
    unknown = [
        f for f in spec.config.model_fields if f not in DeviceConfig.PLACEMENT and f not in params
    ]
    if unknown:
        raise ValueError(
            f"device {spec.name!r}: config field(s) {unknown} are no keyword of "
            f"{spec.driver.__name__}"
        )
    DEVICES[spec.name] = spec
    return spec


def unregister_device(name: str) -> None:
    """Remove a device added by :func:`register_device` (tests, tutorials)."""
    DEVICES.pop(name, None)


def instance_names() -> tuple[str, ...]:
    """Every wire endpoint name, in registry order."""
    return tuple(i for s in DEVICES.values() for i in s.instances)


def spec_of(instance: str) -> tuple[DeviceSpec, int]:
    """The spec and unit index of an instance name (ValueError if unknown)."""
    for s in DEVICES.values():
        if instance in s.instances:
            return s, s.instances.index(instance)
    raise ValueError(f"unknown device {instance!r}; expected one of {instance_names()}")


for _spec in (
    DeviceSpec("vision", VisionBoard, VisionDriver, "cobs", SerialDevice,
               "sim.devices.vision:VisionEmulator",
               "FPGA 3D-vision board: pose and depth frames, COBS + CRC-16 frames"),
    DeviceSpec("radio", UhfRadio, RadioDriver, "kiss", SerialDevice,
               "sim.devices.radio:RadioEmulator",
               "UHF transceiver: KISS + SMACK frames carrying CCSDS space packets"),
    DeviceSpec("wheels", ReactionWheel, ReactionWheelDriver, "can", WheelsDevice,
               "sim.devices.wheel:WheelEmulator", "three reaction wheels (body x, y, z)",
               codec=default_codec, units=3, unit_prefix="wheel"),
    DeviceSpec("battery", Battery, BatteryDriver, "can", CanDevice,
               "sim.devices.battery:BatteryEmulator", "battery and power system",
               codec=default_codec),
    DeviceSpec("valve", InflatableValve, ValveDriver, "can", CanDevice,
               "sim.devices.valve:ValveEmulator", "drag-device inflation valve (arm, open)",
               codec=default_codec),
    DeviceSpec("nozzle", NozzleChip, NozzleDriver, "can", CanDevice,
               "sim.devices.nozzle:NozzleEmulator", "four-nozzle cold-gas chip",
               codec=default_codec),
    DeviceSpec("imu", Imu, ImuDriver, "can", CanDevice, "sim.devices.imu:ImuEmulator",
               "gyro and magnetometer (CAN FD)", codec=default_codec),
    DeviceSpec("magnetorquer", Magnetorquers, MagnetorquerDriver, "can", MagnetorquerDevice,
               "sim.devices.magnetorquer:MagnetorquerEmulator", "three magnetorquer rods",
               codec=default_codec),
    DeviceSpec("gripper", Gripper, GripperDriver, "can", CanDevice,
               "sim.sitl.payload:GripperEmulator", "micro-spine gripper (payload.dbc)",
               codec=payload_codec, optional=True, sitl_only=True),
    DeviceSpec("tether", TetherSensor, TetherSensorDriver, "can", CanDevice,
               "sim.sitl.payload:TetherEmulator", "tether load pin (payload.dbc)",
               codec=payload_codec, optional=True, sitl_only=True),
):  # fmt: skip
    register_device(_spec)


class DeviceSet(Mapping[str, Any]):
    """A module's drivers by device name (``devices.imu``, ``devices["wheels"]``: a tuple
    for a multi-unit kind; None for an optional device that is absent)."""

    def __init__(self, drivers: Mapping[str, Any]) -> None:
        self._d = dict(drivers)

    def __getitem__(self, name: str) -> Any:
        return self._d[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._d)

    def __len__(self) -> int:
        return len(self._d)

    def __getattr__(self, name: str) -> Any:
        try:
            return self.__dict__["_d"][name]
        except KeyError:
            raise AttributeError(f"no device {name!r}; devices: {sorted(self._d)}") from None


def build_drivers(
    configs: Mapping[str, DeviceConfig | None],
    transports: Mapping[str, Any],
    clock: Clock,
    policy: LinkPolicy | None = None,
) -> DeviceSet:
    """The drivers of every configured device (``configs``: kind name → its configuration,
    None = absent) on ``transports`` (instance name → hal transport); a kind whose
    instances have no transport is left None (optional devices) or refused."""
    out: dict[str, Any] = {}
    for name, spec in DEVICES.items():
        cfg = configs.get(name)
        have = [i for i in spec.instances if i in transports]
        if cfg is None or not have:
            if not spec.optional and cfg is not None:
                raise ValueError(f"devices.{name}: no transport for {list(spec.instances)}")
            out[name] = None if spec.units == 1 else ()
            continue
        missing = [i for i in spec.instances if i not in transports]
        if missing:
            raise ValueError(f"devices.{name}: no transport for {missing}")
        drivers = tuple(
            spec.make_driver(transports[i], cfg, u, clock, policy)
            for u, i in enumerate(spec.instances)
        )
        out[name] = drivers[0] if spec.units == 1 else drivers
    return DeviceSet(out)


__all__ = [
    "DEVICES",
    "MEMORY",
    "CanDevice",
    "DeviceConfig",
    "DeviceSet",
    "DeviceSpec",
    "MagnetorquerDevice",
    "SerialDevice",
    "WheelsDevice",
    "build_drivers",
    "instance_names",
    "register_device",
    "spec_of",
    "unregister_device",
]
