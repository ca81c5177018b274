"""Reaction wheel emulator (CAN node = wheel axis 0, 1, 2)."""

from __future__ import annotations

from typing import Any

from sim.devices.base import Emulator
from sim.devices.models.wheel import WheelController, WheelParams
from sim.devices.plant import Plant


class WheelEmulator(Emulator):
    """Answers WHEEL_CMD / WHEEL_LIM with WHEEL_TLM; drives ``plant`` wheel ``node``."""

    REQUESTS = ("WHEEL_CMD", "WHEEL_LIM")

    def __init__(self, plant: Plant, node: int, params: WheelParams | None = None) -> None:
        super().__init__(plant)
        self.node = node
        self.ctrl = WheelController(params)
        self._push()

    def _push(self) -> None:
        net = self.ctrl.update(self.plant.wheel_speed_radps(self.node))
        self.plant.apply_wheel_torque_nm(self.node, net)

    def advance(self) -> None:
        """``Emulator.advance`` without the generic step call: the controller only needs
        re-evaluating at the plant's newest speed (runs for every wheel every frame)."""
        t = self.plant.t_s()
        if t - self._t > 0.0:
            self._t = t
            ctrl = self.ctrl
            node = self.node
            plant = self.plant
            plant.apply_wheel_torque_nm(node, ctrl.update(plant.wheel_speed_radps(node)))

    def step(self, t_s: float, dt_s: float) -> None:
        """Re-evaluate the controller at the new speed (zero-order hold to the plant)."""
        self._push()

    def handle(self, name: str, s: dict[str, float]) -> list[tuple[str, dict[str, Any]]]:
        """Apply the command, reply with telemetry."""
        c = self.ctrl
        if name == "WHEEL_CMD":
            mode = int(s["Mode"])
            if mode in (0, 1, 2):
                c.mode = mode
                if mode == 1:
                    c.speed_set = s["SpeedSetpoint"]
                elif mode == 2:
                    c.torque_set = s["TorqueSetpoint"]
        elif name == "WHEEL_LIM":
            c.max_speed_radps, c.max_torque_nm = s["MaxSpeed"], s["MaxTorque"]
        self._push()
        return [("WHEEL_TLM", self.telemetry())]

    def telemetry(self) -> dict[str, Any]:
        """WHEEL_TLM signals."""
        c = self.ctrl
        return {
            "Speed": self.plant.wheel_speed_radps(self.node),
            "TorqueCmd": c.motor_torque_nm,
            "Current": c.current_a(),
            "Mode": c.mode,
            "SpeedLimited": int(c.speed_limited),
            "TorqueLimited": int(c.torque_limited),
        }
