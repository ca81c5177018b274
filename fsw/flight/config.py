"""``FlightConfig``: one module's flight configuration (TOML), validated with pydantic.

Layout (``deploy/flight.example.toml``)::

    [core]             fsw.core.executive.CoreConfig (module_id, scheduler rate groups, …)
    [keys]             key_file = "/run/credentials/…/module_1.key",
                       state_file = "/var/lib/bolas/link_state" (anti-replay state)
    [serial.<name>]    url, baudrate                 (a pyserial port)
    [can.<name>]       drivers.transports.can_bus.CanBusConfig
    [link]             drivers.link.LinkPolicy (timeout_s, retries, not_responding_after,
                       max_reads)
    [devices.<dev>]    port = a [serial.*] name, or bus = a [can.*] name + node (wheels:
                       nodes = [x, y, z]) and the driver's own options; port/bus = "memory":
                       the transport is injected by the caller (SITL, tests)
    [apps]             rate group of each app task (defaults below)

Devices: vision, radio (serial); wheels, battery, valve, nozzle, imu, magnetorquer (CAN);
optional gripper and tether (CAN, ``drivers/can/payload.dbc``).
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

from drivers.transports.can_bus import CanBusConfig
from fsw.core.executive import CoreConfig

MEMORY = "memory"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SerialPortConfig(_Strict):
    url: str = Field(min_length=1, description="pyserial URL, e.g. /dev/ttyS1")
    baudrate: int = Field(default=115200, gt=0)


class KeysConfig(_Strict):
    key_file: str | None = Field(default=None, description="HMAC key file (0600, outside git)")
    swarm_key_file: str | None = Field(
        default=None, description="crosslink (swarm) HMAC key file, the same on every module"
    )
    state_file: str | None = Field(
        default=None,
        description="anti-replay state (two slot files <state_file>.0/.1 on persistent "
        "storage); unset: memory only, every boot starts fresh (simulations only)",
    )


class LinkConfig(_Strict):
    timeout_s: float = Field(default=0.05, ge=0.0)
    retries: int = Field(default=2, ge=0)
    not_responding_after: int = Field(default=3, ge=1)
    max_reads: int = Field(default=64, ge=1)


class SerialDevice(_Strict):
    port: str = Field(description="a [serial.*] name or 'memory'")


class CanDevice(_Strict):
    bus: str = Field(description="a [can.*] name or 'memory'")
    node: int = Field(default=0, ge=0, le=15)


class WheelsDevice(_Strict):
    bus: str
    nodes: tuple[int, int, int] = (0, 1, 2)
    max_speed_radps: float = Field(default=600.0, gt=0.0)
    max_torque_nm: float = Field(default=0.002, gt=0.0)

    @model_validator(mode="after")
    def _distinct(self) -> WheelsDevice:
        if len(set(self.nodes)) != 3 or not all(0 <= n <= 15 for n in self.nodes):
            raise ValueError(f"nodes = {list(self.nodes)}: expected three distinct nodes 0..15")
        return self


class MagnetorquerDevice(CanDevice):
    am2_per_a: float = Field(default=0.8, gt=0.0)
    max_dipole_am2: float = Field(default=0.2, gt=0.0)


def _memory_serial() -> SerialDevice:
    return SerialDevice(port=MEMORY)


def _memory_can() -> CanDevice:
    return CanDevice(bus=MEMORY)


class DevicesConfig(_Strict):
    vision: SerialDevice = Field(default_factory=_memory_serial)
    radio: SerialDevice = Field(default_factory=_memory_serial)
    wheels: WheelsDevice = Field(default_factory=lambda: WheelsDevice(bus=MEMORY))
    battery: CanDevice = Field(default_factory=_memory_can)
    valve: CanDevice = Field(default_factory=_memory_can)
    nozzle: CanDevice = Field(default_factory=_memory_can)
    imu: CanDevice = Field(default_factory=_memory_can)
    magnetorquer: MagnetorquerDevice = Field(default_factory=lambda: MagnetorquerDevice(bus=MEMORY))
    gripper: CanDevice | None = None
    tether: CanDevice | None = None


class AppsConfig(_Strict):
    """Rate group of each app task (names of ``[core.scheduler] groups``)."""

    comms: str = "medium"
    adcs: str = "medium"
    propulsion: str = "medium"
    capture: str = "medium"
    mapping: str = "medium"
    swarm: str = "medium"
    power: str = "slow"
    disposal: str = "slow"


class FlightConfig(_Strict):
    """The whole flight configuration of one module."""

    core: CoreConfig = CoreConfig()
    keys: KeysConfig = KeysConfig()
    serial: dict[str, SerialPortConfig] = Field(default_factory=dict)
    can: dict[str, CanBusConfig] = Field(default_factory=dict)
    link: LinkConfig = LinkConfig()
    devices: DevicesConfig = DevicesConfig()
    apps: AppsConfig = AppsConfig()

    @model_validator(mode="after")
    def _references(self) -> FlightConfig:
        groups = {g.name for g in self.core.scheduler.groups}
        for app, group in self.apps.model_dump().items():
            if group not in groups:
                raise ValueError(
                    f"apps.{app} = {group!r}: not a rate group (groups: {sorted(groups)})"
                )
        for name, dev in self.devices:
            if dev is None:
                continue
            if isinstance(dev, SerialDevice):
                if dev.port != MEMORY and dev.port not in self.serial:
                    raise ValueError(
                        f"devices.{name}.port = {dev.port!r}: no [serial.{dev.port}] "
                        f"(ports: {sorted(self.serial)} or 'memory')"
                    )
            elif dev.bus != MEMORY and dev.bus not in self.can:
                raise ValueError(
                    f"devices.{name}.bus = {dev.bus!r}: no [can.{dev.bus}] "
                    f"(buses: {sorted(self.can)} or 'memory')"
                )
        return self

    @classmethod
    def from_toml(cls, path: str | Path) -> FlightConfig:
        """Read and validate a TOML file (ValueError / ValidationError name the field)."""
        p = Path(path)
        try:
            data: dict[str, Any] = tomllib.loads(p.read_text())
        except FileNotFoundError:
            raise ValueError(f"--config {str(p)!r}: no such file") from None
        except tomllib.TOMLDecodeError as error:
            raise ValueError(f"{p}: not valid TOML: {error}") from None
        return cls.model_validate(data)

    @classmethod
    def for_module(cls, module_id: int, **core: Any) -> FlightConfig:
        """Every device on injected ('memory') transports: the SITL's configuration."""
        return cls(core=CoreConfig(module_id=module_id, **core))
