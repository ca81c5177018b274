"""Attitude sensors: 3-axis gyro and 3-axis magnetometer in one unit."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from hal.devices.base import Device, Reading


@dataclass(frozen=True, slots=True, kw_only=True)
class ImuReading(Reading):
    """``w_B_radps`` (3,) body angular rate; ``b_B_t`` (3,) magnetic field, tesla;
    ``temperature_k``. Both vectors in the module body frame ``B``."""

    w_B_radps: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    b_B_t: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    temperature_k: float = float("nan")


class Imu(Device, Protocol):
    """The gyro/magnetometer unit."""

    def read(self) -> ImuReading:
        """One sample of rate and field."""
        ...
