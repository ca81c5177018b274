"""Micro-spine gripper (SPEC.md §2): engage onto the target surface, release, report latch.

Not in ``hal.devices`` (whose files belong to the device-interface owner); added here by
the flight-apps work so the capture sequencer can check the latch. A driver over CAN is
``drivers.payload_devices.GripperDriver`` (``drivers/can/payload.dbc``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from hal.devices.base import Device, Reading
from hal.health import CommandResult


@dataclass(frozen=True, slots=True, kw_only=True)
class GripperTelemetry(Reading):
    """``contact``: the spine pad touches a surface (contact switch); ``latched``: the
    spines are engaged and holding; ``stepping``: a crawl step is under way (the pads move
    in turn: the module keeps hold, with part of its spines); ``engaged_fraction`` 0..1 of
    spines that hold; ``motor_current_a`` actuator current."""

    contact: bool = False
    latched: bool = False
    stepping: bool = False
    engaged_fraction: float = float("nan")
    motor_current_a: float = float("nan")


class Gripper(Device, Protocol):
    """The gripper actuator."""

    def engage(self) -> CommandResult:
        """Drive the spines into the surface (latch)."""
        ...

    def release(self) -> CommandResult:
        """Retract the spines."""
        ...

    def step(self, turn_rad: float, length_m: float) -> CommandResult:
        """One crawl step over the surface: turn ``turn_rad`` (about the surface
        normal, right-handed) and move ``length_m`` along the new heading, the spine pads
        lifted and set down in turn so the module keeps hold (``stepping`` until the last
        pad is engaged again). Not a release: that is :meth:`release`."""
        ...

    def read_telemetry(self) -> GripperTelemetry:
        """Contact, latch and engaged fraction."""
        ...
