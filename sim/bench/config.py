"""``BenchConfig``: which emulated device sits on which real port (TOML, pydantic).

Layout (``sim/bench/configs/bench.toml``)::

    [bench]           plant_dt_s, truth_every (plant steps per truth sample), poll_s
    [plant]           BenchPlant initial state: w_B_radps, q_IB, inertia_kgm2, b_I_t,
                      sun_I, mass_kg, wheel_speed_radps
    [serial.<name>]   device = "vision" | "radio"; path = "pty" (a pty pair the bench
                      creates; the flight side opens the slave path written to the
                      ports file) or a device path (e.g. a USB-serial adapter);
                      baudrate (8N1); pace (default: true on a pty, false on a real
                      UART, whose hardware paces itself)
    [can.<name>]      bus = drivers.transports.can_bus.CanBusConfig (interface, channel,
                      bitrate, fd, data_bitrate, options); devices = CAN device names on
                      this channel; window_s (bus-load window)
    [faults.<device>] sim.devices.faults.FaultConfig of one device (drop, corrupt,
                      garbage, delay, dead, stuck, noise, seed)

Devices: those of the device registry (``drivers.registry.DEVICES``) whose emulator runs
on the bench plant — vision, radio (serial); wheel0, wheel1, wheel2, battery, valve,
nozzle, imu, magnetorquer (CAN). Each device on at most one port.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from drivers.registry import DEVICES
from drivers.transports.can_bus import CanBusConfig
from sim.devices.faults import FaultConfig

PTY = "pty"


def serial_devices() -> tuple[str, ...]:
    """Serial device instances of the registry the bench can serve."""
    return tuple(i for s in DEVICES.values() if s.serial and not s.sitl_only for i in s.instances)


def can_devices() -> tuple[str, ...]:
    """CAN device instances of the registry the bench can serve (not those whose
    emulator needs the SITL plant: gripper, load pin)."""
    return tuple(
        i for s in DEVICES.values() if not s.serial and not s.sitl_only for i in s.instances
    )


def bench_devices() -> tuple[str, ...]:
    """Every device instance the bench can serve."""
    return serial_devices() + can_devices()


# the registry's devices at import (the built-in set; a device registered later is seen
# by the validators, which call the functions)
SERIAL_DEVICES = serial_devices()
CAN_DEVICES = can_devices()
BENCH_DEVICES = bench_devices()


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class BenchSection(_Strict):
    plant_dt_s: float = Field(default=0.01, gt=0.0, le=0.1, description="plant step [s]")
    truth_every: int = Field(default=1, ge=1, description="plant steps per truth sample")
    poll_s: float = Field(default=0.001, gt=0.0, le=0.05, description="longest idle wait [s]")


class PlantSection(_Strict):
    w_B_radps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    q_IB: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    inertia_kgm2: tuple[float, float, float] = (2.2e-3, 2.2e-3, 2.2e-3)
    b_I_t: tuple[float, float, float] = (2.0e-5, -1.0e-5, -4.0e-5)
    sun_I: tuple[float, float, float] | None = (0.0, 0.0, 1.0)
    mass_kg: float = Field(default=1.3, gt=0.0)
    wheel_speed_radps: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @field_validator("inertia_kgm2")
    @classmethod
    def _positive(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        if not all(x > 0.0 for x in v):
            raise ValueError(f"inertia_kgm2 = {list(v)}: expected three values > 0 kg·m²")
        return v


class SerialPort(_Strict):
    device: str
    path: str = Field(default=PTY, min_length=1)
    baudrate: int = Field(default=115200, gt=0)
    pace: bool | None = None

    @field_validator("device")
    @classmethod
    def _serial_device(cls, v: str) -> str:
        if v not in serial_devices():
            raise ValueError(f"device = {v!r}: expected a serial device {serial_devices()}")
        return v

    @property
    def paced(self) -> bool:
        """Pace in software: on a pty by default (a real UART paces itself)."""
        return self.path == PTY if self.pace is None else self.pace


class CanPort(_Strict):
    bus: CanBusConfig
    devices: tuple[str, ...] = Field(default_factory=can_devices)
    window_s: float = Field(default=0.1, gt=0.0)

    @field_validator("devices")
    @classmethod
    def _can_devices(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        bad = [d for d in v if d not in can_devices()]
        if bad:
            raise ValueError(f"devices = {list(v)}: {bad} not CAN devices {can_devices()}")
        if len(set(v)) != len(v):
            raise ValueError(f"devices = {list(v)}: a device is listed twice")
        return v

    @model_validator(mode="after")
    def _bitrate(self) -> CanPort:
        if self.bus.bitrate is None:
            raise ValueError(
                f"can bus {self.bus.channel!r}: bitrate missing (bit/s; the pacing and the "
                "bus load are computed from it)"
            )
        return self


class BenchConfig(_Strict):
    """The whole bench: ports, plant, faults."""

    bench: BenchSection = BenchSection()
    plant: PlantSection = PlantSection()
    serial: dict[str, SerialPort] = Field(default_factory=dict)
    can: dict[str, CanPort] = Field(default_factory=dict)
    faults: dict[str, FaultConfig] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _placement(self) -> BenchConfig:
        seen: dict[str, str] = {}
        places: list[tuple[str, tuple[str, ...]]] = [
            (f"serial.{n}", (p.device,)) for n, p in self.serial.items()
        ]
        places += [(f"can.{n}", p.devices) for n, p in self.can.items()]
        for where, devices in places:
            for d in devices:
                if d in seen:
                    raise ValueError(f"{where}: device {d!r} is already on {seen[d]}")
                seen[d] = where
        unknown = sorted(set(self.faults) - set(bench_devices()))
        if unknown:
            raise ValueError(f"faults: unknown device(s) {unknown}; expected {bench_devices()}")
        absent = sorted(set(self.faults) - set(seen))
        if absent:
            raise ValueError(f"faults: device(s) {absent} are on no port of this bench")
        if not seen:
            raise ValueError("no [serial.*] or [can.*] port: the bench would serve nothing")
        return self

    def devices(self) -> list[str]:
        """Every device this bench serves."""
        out = [p.device for p in self.serial.values()]
        for p in self.can.values():
            out += list(p.devices)
        return out

    @classmethod
    def from_toml(cls, path: str | Path) -> BenchConfig:
        """Read and validate a TOML file (ValueError / ValidationError name the field)."""
        p = Path(path)
        try:
            data: dict[str, Any] = tomllib.loads(p.read_text())
        except FileNotFoundError:
            raise ValueError(f"--config {str(p)!r}: no such file") from None
        except tomllib.TOMLDecodeError as error:
            raise ValueError(f"{p}: not valid TOML: {error}") from None
        return cls.model_validate(data)
