"""Battery / EPS emulator (CAN)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from sim.devices.base import Emulator
from sim.devices.models.battery import BatteryModel, BatteryParams
from sim.devices.plant import Plant


class BatteryEmulator(Emulator):
    """Answers EPS_CMD with EPS_BATT / EPS_POWER. ``extra_load_w``: optional callable
    giving power drawn by other emulated devices (heater, radio TX), W; without one, the
    plant's own ``extra_load_w()`` when it has one (the SITL gripper's crawl steps)."""

    REQUESTS = ("EPS_CMD",)

    def __init__(
        self,
        plant: Plant,
        params: BatteryParams | None = None,
        node: int = 0,
        extra_load_w: Callable[[], float] | None = None,
    ) -> None:
        super().__init__(plant)
        self.node = node
        self.model = BatteryModel(params)
        # a plant that draws power itself (the SITL's gripper steps) offers extra_load_w
        plant_load = getattr(plant, "extra_load_w", None)
        self.extra_load_w = extra_load_w or plant_load or (lambda: 0.0)
        self.model.step(0.0, plant.sun_B(), self.extra_load_w())

    def step(self, t_s: float, dt_s: float) -> None:
        """Energy bookkeeping over the step (Sun direction at its start)."""
        self.model.step(dt_s, self.plant.sun_B(), self.extra_load_w())

    def handle(self, name: str, s: dict[str, float]) -> list[tuple[str, dict[str, Any]]]:
        """Query pages or switch a load."""
        m = self.model
        action = int(s["Action"])
        if action == 0:
            return [("EPS_BATT", {
                "Voltage": m.voltage_v(), "Current": m.current_a(), "Soc": 100.0 * m.soc,
                "Temperature": m.p.temperature_k,
            })]  # fmt: skip
        if action == 2:
            m.set_switch(int(s["SwitchIndex"]), bool(s["SwitchOn"]))
            m.load_w = m.switched_load_w() + self.extra_load_w()
        return [("EPS_POWER", {
            "SolarPower": m.solar_w, "Switches": m.switches, "LoadPower": m.load_w,
        })]  # fmt: skip
