"""Battery and EPS: energy bookkeeping, state of charge, solar input, voltage curve.

Energy balance (per step dt, powers held constant over the step):

    P_solar = P_solar_max · max(0, cos θ)     θ angle between Sun and panel normal
    P_load  = P_base + Σ_on P_switch_i + P_extra
    E ← clip(E + (P_solar − P_load)·dt, 0, E_capacity)

(energy clipped at full or empty is counted in ``clipped_j``). State of charge = E /
E_capacity. Terminal voltage V = n_series · OCV(SoC) + I·R_internal with I = P_net / (n ·
OCV) the battery current, positive when charging. OCV: a typical Li-ion cell curve
(piecewise linear) *(assumed)*. Defaults: 38 Wh, 2 W solar (SPEC §2), 2S pack.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

_OCV_SOC = (0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
_OCV_V = (3.0, 3.3, 3.45, 3.55, 3.62, 3.68, 3.73, 3.8, 3.88, 3.97, 4.07, 4.2)


class BatteryParams(BaseModel):
    """Battery / EPS parameters."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    capacity_wh: float = Field(default=38.0, gt=0.0)
    soc0: float = Field(default=0.8, ge=0.0, le=1.0)
    solar_max_w: float = Field(default=2.0, ge=0.0)
    panel_normal_B: tuple[float, float, float] = (0.0, 0.0, 1.0)
    cells_series: int = Field(default=2, ge=1)
    internal_resistance_ohm: float = Field(default=0.08, ge=0.0)
    temperature_k: float = 293.15
    base_load_w: float = Field(default=0.6, ge=0.0)
    switch_load_w: tuple[float, ...] = (1.5, 0.8, 0.5, 0.5, 0.3, 0.3, 0.2, 0.2)
    switches0: int = Field(default=0b00000011, ge=0, le=255)


class BatteryModel:
    """State and stepping of the battery."""

    def __init__(self, params: BatteryParams | None = None) -> None:
        self.p = params or BatteryParams()
        if len(self.p.switch_load_w) != 8:
            raise ValueError(f"switch_load_w has {len(self.p.switch_load_w)} entries, expected 8")
        self.capacity_j = self.p.capacity_wh * 3600.0
        n = np.asarray(self.p.panel_normal_B, dtype=float)
        self._normal = (n, np.linalg.norm(n))  # (params are frozen: once, not per step)
        self.energy_j = self.p.soc0 * self.capacity_j
        self.switches = self.p.switches0
        self.solar_w = 0.0
        self.load_w = self.p.base_load_w
        self.net_w = 0.0
        self.clipped_j = 0.0
        self.solar_in_j = 0.0
        self.load_out_j = 0.0

    @property
    def soc(self) -> float:
        """State of charge, 0..1."""
        return self.energy_j / self.capacity_j

    def ocv_v(self) -> float:
        """Open-circuit pack voltage, V."""
        return self.p.cells_series * float(np.interp(self.soc, _OCV_SOC, _OCV_V))

    def current_a(self) -> float:
        """Battery current (positive charging), A."""
        return self.net_w / self.ocv_v()

    def voltage_v(self) -> float:
        """Terminal voltage, V."""
        return self.ocv_v() + self.current_a() * self.p.internal_resistance_ohm

    def solar_power_w(self, sun_B: np.ndarray | None) -> float:
        """Solar input for Sun direction ``sun_B`` (None: eclipse), W."""
        if sun_B is None:
            return 0.0
        n, n_norm = self._normal
        cos = float(np.dot(sun_B, n) / (np.linalg.norm(sun_B) * n_norm))
        return self.p.solar_max_w * max(0.0, cos)

    def switched_load_w(self) -> float:
        """Base load plus the loads switched on, W."""
        on = sum(w for i, w in enumerate(self.p.switch_load_w) if self.switches >> i & 1)
        return self.p.base_load_w + on

    def step(self, dt_s: float, sun_B: np.ndarray | None, extra_load_w: float = 0.0) -> None:
        """Advance by ``dt_s`` with the given Sun direction and extra load."""
        self.solar_w = self.solar_power_w(sun_B)
        self.load_w = self.switched_load_w() + extra_load_w
        self.net_w = self.solar_w - self.load_w
        e = self.energy_j + self.net_w * dt_s
        clipped = min(max(e, 0.0), self.capacity_j)
        self.clipped_j += abs(e - clipped)
        self.energy_j = clipped
        self.solar_in_j += self.solar_w * dt_s
        self.load_out_j += self.load_w * dt_s

    def set_switch(self, index: int, on: bool) -> None:
        """Switch load ``index``."""
        if not 0 <= index < 8:
            raise ValueError(f"switch index {index} outside 0..7")
        self.switches = (self.switches | (1 << index)) if on else (self.switches & ~(1 << index))
