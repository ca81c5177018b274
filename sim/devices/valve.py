"""Inflatable valve emulator (CAN)."""

from __future__ import annotations

from typing import Any

from drivers.devices.valve import ARM_KEY
from sim.devices.base import Emulator
from sim.devices.models.inflatable import InflatableModel, InflatableParams
from sim.devices.plant import Plant

CLOSED, ARMED, OPEN = 0, 1, 2


class ValveEmulator(Emulator):
    """Answers VALVE_CMD with VALVE_TLM. Open needs ARMED and the key; arm needs the key."""

    REQUESTS = ("VALVE_CMD",)

    def __init__(self, plant: Plant, params: InflatableParams | None = None, node: int = 0):
        super().__init__(plant)
        self.node = node
        self.model = InflatableModel(params)
        self.state = CLOSED
        self.rejected = False

    def step(self, t_s: float, dt_s: float) -> None:
        """Pressure build-up and leak."""
        self.model.step(dt_s)
        self.plant.set_inflation_pressure_pa(self.model.pressure_pa)

    def handle(self, name: str, s: dict[str, float]) -> list[tuple[str, dict[str, Any]]]:
        """State machine, then telemetry."""
        action, key = int(s["Action"]), int(s["ArmKey"])
        ok = True
        if action == 1:
            ok = key == ARM_KEY and self.state == CLOSED
            self.state = ARMED if ok else self.state
        elif action == 2:
            ok = self.state == ARMED
            self.state = CLOSED if ok else self.state
        elif action == 3:
            ok = key == ARM_KEY and self.state == ARMED
            self.state = OPEN if ok else self.state
        elif action == 4:
            self.state = CLOSED
        elif action != 0:
            ok = False
        self.rejected = not ok
        self.model.open = self.state == OPEN
        return [("VALVE_TLM", {
            "State": self.state, "Rejected": int(self.rejected), "Pressure": self.model.pressure_pa,
        })]  # fmt: skip
