"""Reaction wheel with its motor controller (speed and torque modes)."""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Protocol

from hal.devices.base import Device, Reading
from hal.health import CommandResult


class WheelMode(enum.IntEnum):
    """Motor controller mode (the value is the wire code)."""

    IDLE = 0  # motor unpowered, wheel coasts
    SPEED = 1  # closed-loop on wheel speed
    TORQUE = 2  # open-loop motor torque


@dataclass(frozen=True, slots=True, kw_only=True)
class WheelTelemetry(Reading):
    """Wheel state: ``speed_radps`` (about the wheel axis), ``current_a`` motor current,
    ``torque_cmd_nm`` motor torque the controller is applying, ``mode``, the limit flags
    (the controller is clipping)."""

    speed_radps: float = float("nan")
    current_a: float = float("nan")
    torque_cmd_nm: float = float("nan")
    mode: WheelMode = WheelMode.IDLE
    speed_limited: bool = False
    torque_limited: bool = False


class ReactionWheel(Device, Protocol):
    """One reaction wheel."""

    def set_speed_radps(self, speed_radps: float) -> CommandResult:
        """Speed mode with this setpoint."""
        ...

    def set_torque_nm(self, torque_nm: float) -> CommandResult:
        """Torque mode with this motor torque."""
        ...

    def idle(self) -> CommandResult:
        """Unpower the motor (wheel coasts down on friction)."""
        ...

    def set_limits(self, max_speed_radps: float, max_torque_nm: float) -> CommandResult:
        """Controller limits (it clips setpoints and torque to these)."""
        ...

    def read_telemetry(self) -> WheelTelemetry:
        """Speed, current, mode, limit flags."""
        ...
