"""Nozzle chip emulator (CAN)."""

from __future__ import annotations

from typing import Any

import numpy as np

from sim.devices.base import Emulator
from sim.devices.models.thruster import ThrusterModel, ThrusterParams
from sim.devices.plant import Plant

_ZERO4 = np.zeros(4)
_ZERO4.flags.writeable = False  # shared idle thrust: the plant copies what it is given


class NozzleEmulator(Emulator):
    """Answers NOZZLE_CMD with NOZZLE_TLM; pushes nozzle thrust and mass flow to the plant.

    ``prepare(dt)`` before a plant step pushes the mean thrust over the coming step (a
    pulse ending, or the propellant running out, inside it is prorated), and ``advance``
    after it consumes exactly that: the plant's impulse and mass and the model's
    propellant agree to rounding. Without ``prepare`` the thrust at the start of the step
    is held (pulse ends quantised to the step)."""

    REQUESTS = ("NOZZLE_CMD",)

    def __init__(self, plant: Plant, params: ThrusterParams | None = None, node: int = 0):
        super().__init__(plant)
        self.node = node
        self.model = ThrusterModel(params)
        self.plant.apply_thrust(_ZERO4, 0.0)
        self._zero_held = True  # what this emulator last pushed was zero thrust and flow

    def _hold(self, thrust: np.ndarray, mdot: float) -> None:
        """Push ``thrust`` and ``mdot`` unless both are zero and zero is already held (the
        idle frames: nothing to write again)."""
        if mdot == 0.0 and (thrust is _ZERO4 or not thrust.any()):
            if self._zero_held:
                return
            self._zero_held = True
        else:
            self._zero_held = False
        self.plant.apply_thrust(thrust, mdot)

    def prepare(self, dt_s: float) -> None:
        """Hold the mean thrust of the coming step ``dt_s`` in the plant."""
        t = self.plant.t_s()
        if t - self._t > 0.0:  # ``advance()`` (the plant time read once)
            self.step(self._t, t - self._t)
            self._t = t
        m = self.model
        if t >= m.fire_until_s or m.propellant_kg <= 0.0 or dt_s <= 0.0:
            self._hold(_ZERO4, 0.0)  # idle: what ``preview`` gives, without its arrays
            return
        thrust, mdot, _ = m.preview(t, dt_s)
        self._hold(thrust, mdot)

    def step(self, t_s: float, dt_s: float) -> None:
        """Propellant, temperature; then hold the thrust for the next step."""
        self.model.step(t_s, dt_s)
        self._push(t_s + dt_s)

    def _push(self, t_s: float) -> None:
        m = self.model
        if t_s >= m.fire_until_s or m.propellant_kg <= 0.0:  # idle: zero thrust and flow
            self._hold(_ZERO4, 0.0)
            return
        thrust = m.nozzle_thrust_n(t_s)
        self._hold(thrust, float(thrust.sum()) / (9.80665 * m.p.isp_s))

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
