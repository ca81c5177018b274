"""Battery and electrical power system (EPS) with switchable loads."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from hal.devices.base import Device, Reading
from hal.health import CommandResult

#: Number of switchable load outputs.
LOAD_SWITCH_COUNT = 8


@dataclass(frozen=True, slots=True, kw_only=True)
class BatteryTelemetry(Reading):
    """``voltage_v`` battery terminal voltage; ``current_a`` battery current, positive
    when charging; ``state_of_charge`` 0..1; ``temperature_k``; ``solar_power_w`` solar
    array input; ``load_power_w`` power drawn by the switched loads; ``load_switches``
    on/off of each output (index = switch number)."""

    voltage_v: float = float("nan")
    current_a: float = float("nan")
    state_of_charge: float = float("nan")
    temperature_k: float = float("nan")
    solar_power_w: float = float("nan")
    load_power_w: float = float("nan")
    load_switches: tuple[bool, ...] = ()


class Battery(Device, Protocol):
    """The battery / EPS."""

    def read_telemetry(self) -> BatteryTelemetry:
        """Voltage, current, state of charge, temperature, solar input, switches."""
        ...

    def set_load_switch(self, index: int, on: bool) -> CommandResult:
        """Switch output ``index`` (0..7) on or off."""
        ...
