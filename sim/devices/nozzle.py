"""Nozzle chip emulator (CAN)."""

from __future__ import annotations

from typing import Any

import numpy as np

from sim.devices.base import Emulator
from sim.devices.models.thruster import ThrusterModel, ThrusterParams
from sim.devices.plant import Plant


class NozzleEmulator(Emulator):
    """Answers NOZZLE_CMD with NOZZLE_TLM; pushes nozzle thrust and mass flow to the plant.

    The thrust pushed for a step is the thrust at its start, prorated when the pulse ends
    (or the propellant runs out) inside the step, so the plant's impulse is exact for
    pulses longer than a step."""

    REQUESTS = ("NOZZLE_CMD",)

    def __init__(self, plant: Plant, params: ThrusterParams | None = None, node: int = 0):
        super().__init__(plant)
        self.node = node
        self.model = ThrusterModel(params)
        self.plant.apply_thrust(np.zeros(4), 0.0)

    def step(self, t_s: float, dt_s: float) -> None:
        """Propellant, temperature; then hold the thrust for the next step."""
        self.model.step(t_s, dt_s)
        self._push(t_s + dt_s)

    def _push(self, t_s: float) -> None:
        m = self.model
        thrust = m.nozzle_thrust_n(t_s)
        self.plant.apply_thrust(thrust, float(thrust.sum()) / (9.80665 * m.p.isp_s))

    def handle(self, name: str, s: dict[str, float]) -> list[tuple[str, dict[str, Any]]]:
        """Fire, heater, or query."""
        m, t = self.model, self.plant.t_s()
        action = int(s["Action"])
        if action == 1 and int(s["FireMask"]) and s["PulseDuration"] > 0:
            m.fire(t, int(s["FireMask"]), s["PulseDuration"])
        elif action == 2:
            m.heater_enabled, m.heater_setpoint_k = bool(s["HeaterOn"]), s["HeaterSetpoint"]
        self._push(t)
        return [("NOZZLE_TLM", {
            "ChamberPressure": m.chamber_pressure_pa(), "Temperature": m.temperature_k,
            "FiringMask": m.open_mask(t), "HeaterOn": int(m.heater_enabled),
            "Fault": 0, "PulsesFired": m.pulses_fired & 0xFF,
        })]  # fmt: skip
