"""Three orthogonal magnetorquer coils."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from hal.devices.base import Device, Reading
from hal.health import CommandResult


@dataclass(frozen=True, slots=True, kw_only=True)
class MagnetorquerTelemetry(Reading):
    """``m_B_am2`` (3,) dipole being produced, A·m², in ``B``; ``current_a`` (3,) coil
    currents; ``saturated`` per axis: the command was clipped to the coil's maximum."""

    m_B_am2: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    current_a: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    saturated: tuple[bool, bool, bool] = (False, False, False)


class Magnetorquers(Device, Protocol):
    """The magnetorquer driver board."""

    def set_dipole_am2(self, m_B_am2: np.ndarray) -> CommandResult:
        """Command the dipole (3,), A·m², body frame."""
        ...

    def read_telemetry(self) -> MagnetorquerTelemetry:
        """Produced dipole, coil currents, saturation."""
        ...
