"""MEMS nozzle chip: 4 nozzles of a sublimate cold-gas thruster."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from hal.devices.base import Device, Reading
from hal.health import CommandResult

#: Number of nozzles on the chip; fire masks use bits 0..3.
NOZZLE_COUNT = 4


@dataclass(frozen=True, slots=True, kw_only=True)
class NozzleTelemetry(Reading):
    """Thruster housekeeping.

    ``chamber_pressure_pa``: plenum pressure; ``temperature_k``: propellant/chip
    temperature; ``heater_on``; ``firing_mask``: nozzles open now (bit i = nozzle i);
    ``pulses_fired``: pulse commands executed since power-up, modulo 256.
    """

    chamber_pressure_pa: float = float("nan")
    temperature_k: float = float("nan")
    heater_on: bool = False
    firing_mask: int = 0
    pulses_fired: int = 0


class NozzleChip(Device, Protocol):
    """The nozzle chip."""

    def fire(self, mask: int, pulse_s: float) -> CommandResult:
        """Open the nozzles in ``mask`` (bits 0..3) for ``pulse_s`` seconds."""
        ...

    def set_heater(self, on: bool, setpoint_k: float) -> CommandResult:
        """Heater on/off with its thermostat setpoint, kelvin."""
        ...

    def read_telemetry(self) -> NozzleTelemetry:
        """Pressure, temperature, heater, firing state."""
        ...
