"""Tether tension sensor at the module's tether attachment (a strain-gauge load pin).

No device of SPEC.md §2 measures tether tension; the capture sequencer needs it (tethers
taut after separation, contact and wrap during capture), so this interface is *assumed*
and added by the flight-apps work. Driver: ``drivers.payload_devices.TetherSensorDriver``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from hal.devices.base import Device, Reading


@dataclass(frozen=True, slots=True, kw_only=True)
class TetherReading(Reading):
    """``tension_n`` tether tension at the attachment, newtons (>= 0: a tether only pulls);
    ``deployed_length_m`` tether paid out from the attachment, metres (NaN if unknown)."""

    tension_n: float = float("nan")
    deployed_length_m: float = float("nan")


class TetherSensor(Device, Protocol):
    """The tether load pin."""

    def read(self) -> TetherReading:
        """One sample of tension."""
        ...
