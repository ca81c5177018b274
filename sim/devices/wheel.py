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


class WheelBank:
    """The wheels of one module advanced together each frame: the same per-wheel work as
    each ``WheelEmulator.advance`` in turn (same order, same floats), with the plant time
    read once and, where the plant offers them (the SITL's ``ModuleView``), the three
    speeds read and the three torques written in one call each
    (``wheel_speeds_radps`` / ``apply_wheel_torques_nm``).

    Every wheel must sit on the same ``plant`` and the bank must be the only caller of
    their ``advance`` in the frame loop (their endpoints still call it before a request).
    """

    def __init__(self, wheels: tuple[WheelEmulator, ...] | list[WheelEmulator]) -> None:
        self.wheels = tuple(wheels)
        plants = {id(w.plant) for w in self.wheels}
        if len(plants) != 1:
            raise ValueError(f"WheelBank: {len(plants)} plants for {len(self.wheels)} wheels; "
                             "expected one")  # fmt: skip
        self.plant = self.wheels[0].plant
        self._nodes = tuple(w.node for w in self.wheels)
        self._batched = self._nodes == (0, 1, 2) and hasattr(self.plant, "wheel_speeds_radps")

    def advance(self) -> None:
        """Each wheel's ``advance`` (see the class docstring)."""
        plant = self.plant
        t = plant.t_s()
        wheels = self.wheels
        if self._batched:
            w0, w1, w2 = wheels
            if t - w0._t > 0.0 and t - w1._t > 0.0 and t - w2._t > 0.0:
                s0, s1, s2 = plant.wheel_speeds_radps()  # type: ignore[attr-defined]
                w0._t = w1._t = w2._t = t
                plant.apply_wheel_torques_nm(  # type: ignore[attr-defined]
                    w0.ctrl.update(s0), w1.ctrl.update(s1), w2.ctrl.update(s2)
                )
                return
        for w in wheels:
            if t - w._t > 0.0:
                w._t = t
                node = w.node
                plant.apply_wheel_torque_nm(node, w.ctrl.update(plant.wheel_speed_radps(node)))
