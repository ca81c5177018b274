"""Inflatable drag device: sublimate valve with its pressure sensor."""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Protocol

from hal.devices.base import Device, Reading
from hal.health import CommandResult


class ValveState(enum.IntEnum):
    """Valve state (the value is the wire code). Opening needs ``ARMED`` first."""

    CLOSED = 0
    ARMED = 1
    OPEN = 2


@dataclass(frozen=True, slots=True, kw_only=True)
class ValveTelemetry(Reading):
    """``state`` of the valve and ``pressure_pa`` inside the inflatable."""

    state: ValveState = ValveState.CLOSED
    pressure_pa: float = float("nan")


class InflatableValve(Device, Protocol):
    """The inflatable's valve (two-step: arm, then open)."""

    def arm(self) -> CommandResult:
        """Arm the valve (required before open)."""
        ...

    def disarm(self) -> CommandResult:
        """Disarm (only from ARMED; an open valve must be closed first)."""
        ...

    def open(self) -> CommandResult:
        """Open (only when ARMED); vapour flows into the inflatable."""
        ...

    def close(self) -> CommandResult:
        """Close (goes back to CLOSED, disarmed)."""
        ...

    def read_telemetry(self) -> ValveTelemetry:
        """State and pressure."""
        ...
