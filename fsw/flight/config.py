"""``FlightConfig``: one module's flight configuration (TOML), validated with pydantic.

Layout (``deploy/flight.example.toml``)::

    [core]             fsw.core.executive.CoreConfig (module_id, scheduler rate groups, …)
    [keys]             key_file = "/run/credentials/…/module_1.key"
    [serial.<name>]    url, baudrate                 (a pyserial port)
    [can.<name>]       drivers.transports.can_bus.CanBusConfig
    [link]             drivers.link.LinkPolicy (timeout_s, retries, not_responding_after,
                       max_reads)
    [devices.<dev>]    port = a [serial.*] name, or bus = a [can.*] name + node (wheels:
                       nodes = [x, y, z]) and the driver's own options; port/bus = "memory":
                       the transport is injected by the caller (SITL, tests)
    [apps]             enabled = the app set (default: every registered app);
                       [apps.groups] rate group per app (default: each app's own)

Devices and their fields: the device registry ``drivers.registry.DEVICES``; apps:
``fsw.flight.apps.APPS``.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from drivers.registry import (
    DEVICES,
    MEMORY,
    CanDevice,
    DeviceConfig,
    MagnetorquerDevice,
    SerialDevice,
    WheelsDevice,
)
from drivers.transports.can_bus import CanBusConfig
from fsw.core.executive import CoreConfig

__all__ = [
    "MEMORY",
    "AppsConfig",
    "CanDevice",
    "DevicesConfig",
    "FlightConfig",
    "MagnetorquerDevice",
    "SerialDevice",
    "WheelsDevice",
]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SerialPortConfig(_Strict):
    url: str = Field(min_length=1, description="pyserial URL, e.g. /dev/ttyS1")
    baudrate: int = Field(default=115200, gt=0)


class KeysConfig(_Strict):
    key_file: str | None = Field(default=None, description="HMAC key file (0600, outside git)")


class LinkConfig(_Strict):
    timeout_s: float = Field(default=0.05, ge=0.0)
    retries: int = Field(default=2, ge=0)
    not_responding_after: int = Field(default=3, ge=1)
    max_reads: int = Field(default=64, ge=1)


class DevicesConfig(BaseModel):
    """``[devices.<name>]``: one table per device of the registry (``drivers.registry``),
    validated with that device's own configuration model. A required device left out is
    on an injected ('memory') transport with default options; an optional one (gripper,
    tether) is absent unless given."""

    model_config = ConfigDict(extra="allow", frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _by_registry(cls, data: Any) -> dict[str, Any]:
        if isinstance(data, DevicesConfig):
            return data.configs()
        if not isinstance(data, dict):
            raise ValueError(f"devices = {data!r}: expected a table of devices")
        unknown = sorted(set(data) - set(DEVICES))
        if unknown:
            raise ValueError(f"devices: unknown device(s) {unknown}; registered: {list(DEVICES)}")
        out: dict[str, Any] = {}
        for name, spec in DEVICES.items():
            value = data.get(name)
            if value is None:
                out[name] = None if spec.optional else spec.default_config()
            elif isinstance(value, spec.config):
                out[name] = value
            else:
                try:
                    out[name] = spec.config.model_validate(value)
                except ValidationError as error:
                    raise ValueError(f"devices.{name}: {_brief(error)}") from None
        return out

    def configs(self) -> dict[str, DeviceConfig | None]:
        """Device name → its configuration (None: an absent optional device)."""
        return dict(self.__pydantic_extra__ or {})

    if TYPE_CHECKING:  # pydantic serves the devices as attributes (its extras)

        def __getattr__(self, name: str) -> Any: ...


def _brief(error: ValidationError) -> str:
    """A pydantic error as one line: ``field: message`` per error."""
    return "; ".join(
        f"{'.'.join(str(p) for p in e['loc']) or 'value'}: {e['msg']}" for e in error.errors()
    )


class AppsConfig(_Strict):
    """The app set of this module and the rate group of each app task.

    ``enabled``: app names (``fsw.flight.apps.APPS``) to build, default every registered
    app; an app that needs another (capture needs swarm and mapping) needs it enabled.
    ``groups``: rate group per app (names of ``[core.scheduler] groups``), overriding the
    app's declared default."""

    enabled: tuple[str, ...] | None = None
    groups: dict[str, str] = Field(default_factory=dict)

    def selected(self) -> list[str]:
        """The enabled apps in registry order (ValueError on an unknown or unmet name)."""
        from fsw.flight.apps import APPS

        names = list(APPS) if self.enabled is None else list(self.enabled)
        unknown = sorted(set(names) - set(APPS))
        if unknown:
            raise ValueError(f"apps.enabled: unknown app(s) {unknown}; registered: {list(APPS)}")
        for name in names:
            missing = [n for n in APPS[name].needs if n not in names]
            if missing:
                raise ValueError(f"apps.enabled: {name!r} needs {missing} enabled too")
        return [n for n in APPS if n in names]

    def group_of(self, name: str) -> str:
        """Rate group of app ``name``."""
        from fsw.flight.apps import APPS

        return self.groups.get(name, APPS[name].group)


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
        selected = self.apps.selected()
        unknown = sorted(set(self.apps.groups) - set(selected))
        if unknown:
            raise ValueError(f"apps.groups: {unknown} are not enabled apps ({selected})")
        for app in selected:
            group = self.apps.group_of(app)
            if group not in groups:
                raise ValueError(
                    f"apps.groups.{app} = {group!r}: not a rate group (groups: {sorted(groups)})"
                )
        for name, dev in self.devices.configs().items():
            if dev is None:
                continue
            if isinstance(dev, SerialDevice):
                if dev.port != MEMORY and dev.port not in self.serial:
                    raise ValueError(
                        f"devices.{name}.port = {dev.port!r}: no [serial.{dev.port}] "
                        f"(ports: {sorted(self.serial)} or 'memory')"
                    )
            elif dev.where != MEMORY and dev.where not in self.can:
                raise ValueError(
                    f"devices.{name}.bus = {dev.where!r}: no [can.{dev.where}] "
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
