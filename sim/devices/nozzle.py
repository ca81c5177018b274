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
            if not self._zero_held:  # (``_hold`` of zero with zero held does nothing)
                self._hold(_ZERO4, 0.0)  # idle: what ``preview`` gives, without its arrays
            return
        thrust, mdot, _ = m.preview(t, dt_s)
        self._hold(thrust, mdot)

    def advance(self) -> None:
        """``Emulator.advance`` (the model up to plant time) with ``step``'s idle path in
        line: the same calls on the model, one call fewer each frame."""
        t = self.plant.t_s()
        t0 = self._t
        dt = t - t0
        if dt > 0.0:
            m = self.model
            if t0 >= m.fire_until_s or m.propellant_kg <= 0.0:  # ``step``'s idle path
                m.step_thermal(dt)
                if not self._zero_held:
                    self._hold(_ZERO4, 0.0)
            else:
                self.step(t0, dt)
            self._t = t

    def step(self, t_s: float, dt_s: float) -> None:
        """Propellant, temperature; then hold the thrust for the next step."""
        m = self.model
        if dt_s > 0.0 and m.idle(t_s):
            # idle from t_s on (so at t_s + dt_s too, propellant unchanged): ``model.step``
            # changes the temperature only, and ``_push`` holds zero — nothing to write
            # again when zero is held already
            m.step_thermal(dt_s)
            if not self._zero_held:
                self._hold(_ZERO4, 0.0)
            return
        m.step(t_s, dt_s)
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
