"""IMU emulator (CAN FD): gyro and magnetometer with bias and white noise.

gyro = ω_B + b_g + N(0, σ_g²), magnetometer = B_B + b_m + N(0, σ_m²), per sample.
Defaults *(assumed, MEMS class)*: σ_g = 1e-4 rad/s, σ_m = 5e-8 T, zero biases.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from sim.devices.base import Emulator
from sim.devices.plant import Plant


class ImuParams(BaseModel):
    """Sensor errors."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    gyro_noise_radps: float = Field(default=1.0e-4, ge=0.0)
    gyro_bias_radps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mag_noise_t: float = Field(default=5.0e-8, ge=0.0)
    mag_bias_t: tuple[float, float, float] = (0.0, 0.0, 0.0)
    temperature_k: float = 293.15
    seed: int = 0


class ImuEmulator(Emulator):
    """Answers IMU_REQ with IMU_TLM."""

    REQUESTS = ("IMU_REQ",)

    def __init__(self, plant: Plant, params: ImuParams | None = None, node: int = 0) -> None:
        super().__init__(plant)
        self.node = node
        self.p = params or ImuParams()
        self.rng = np.random.default_rng(self.p.seed)
        self._gyro_bias = np.array(self.p.gyro_bias_radps, dtype=float)
        self._mag_bias = np.array(self.p.mag_bias_t, dtype=float)
        self._sigma = np.repeat([self.p.gyro_noise_radps, self.p.mag_noise_t], 3)

    def sample(self) -> tuple[np.ndarray, np.ndarray]:
        """One (gyro rad/s, field T) sample."""
        # one draw of 6 (gyro, then magnetometer): the numbers two normal(0, σ, 3) give
        # (σ·z per element; an array σ in normal() would cost a validation pass)
        noise = self.rng.standard_normal(6) * self._sigma
        w = self.plant.w_B_radps() + self._gyro_bias
        b = self.plant.b_B_t() + self._mag_bias
        return w + noise[:3], b + noise[3:]

    def handle(self, name: str, s: dict[str, float]) -> list[tuple[str, dict[str, Any]]]:
        """One sample."""
        w, b = self.sample()
        (wx, wy, wz), (bx, by, bz) = w.tolist(), b.tolist()
        return [("IMU_TLM", {
            "RateX": wx, "RateY": wy, "RateZ": wz,
            "FieldX": bx, "FieldY": by, "FieldZ": bz,
            "Temperature": self.p.temperature_k, "Status": 0,
        })]  # fmt: skip
