"""Magnetorquer board emulator (CAN): coil currents clipped to the maximum, dipole to the
plant. Defaults *(assumed)*: 0.25 A maximum, coil constant 0.8 A·m²/A."""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from sim.devices.base import Emulator
from sim.devices.plant import Plant

_AXES = ("CurrentX", "CurrentY", "CurrentZ")


class MagnetorquerParams(BaseModel):
    """Coils."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    max_current_a: float = Field(default=0.25, gt=0.0)
    am2_per_a: float = Field(default=0.8, gt=0.0)


class MagnetorquerEmulator(Emulator):
    """Answers MTQ_CMD with MTQ_TLM."""

    REQUESTS = ("MTQ_CMD",)

    def __init__(self, plant: Plant, params: MagnetorquerParams | None = None, node: int = 0):
        super().__init__(plant)
        self.node = node
        self.p = params or MagnetorquerParams()
        self.current_a = np.zeros(3)
        self.saturated = 0

    def handle(self, name: str, s: dict[str, float]) -> list[tuple[str, dict[str, Any]]]:
        """Set (Action 1) or query."""
        if int(s["Action"]) == 1:
            cmd = (float(s["CurrentX"]), float(s["CurrentY"]), float(s["CurrentZ"]))
            lim = self.p.max_current_a
            clipped = [min(max(c, -lim), lim) for c in cmd]  # = np.clip(cmd, -lim, lim)
            self.current_a = np.array(clipped)
            self.saturated = sum(1 << i for i in range(3) if abs(cmd[i]) > lim)
            self.plant.apply_dipole_am2(self.current_a * self.p.am2_per_a)
        cx, cy, cz = self.current_a.tolist()
        return [("MTQ_TLM", {
            "CurrentX": cx, "CurrentY": cy, "CurrentZ": cz, "Saturated": self.saturated,
            "Fault": 0,
        })]  # fmt: skip
