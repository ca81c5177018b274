"""Battery / EPS driver (CAN: EPS_CMD → EPS_BATT or EPS_POWER)."""

from __future__ import annotations

from drivers.devices.can_common import NAN, CanDriver, finite
from hal.devices.battery import LOAD_SWITCH_COUNT, BatteryTelemetry
from hal.health import CommandResult, Fault


class BatteryDriver(CanDriver):
    """``hal.devices.Battery`` over CAN. ``read_telemetry`` makes two exchanges (battery
    page, power page); the reading is valid only when both are."""

    REPLIES = ("EPS_BATT", "EPS_POWER")

    def read_telemetry(self) -> BatteryTelemetry:
        """Voltage, current, SoC, temperature, solar and load power, switch states."""
        batt = self._check(self.link.exchange("EPS_CMD", {"Action": 0}, "EPS_BATT"))
        power = self._check(self.link.exchange("EPS_CMD", {"Action": 1}, "EPS_POWER"))
        b, p = batt.signals, power.signals
        fault = batt.fault if batt.fault is not Fault.NONE else power.fault
        switches = p.get("Switches", NAN)
        soc = b.get("Soc", NAN)
        return BatteryTelemetry(
            t_s=power.t_s,
            valid=batt.valid and power.valid,
            fault=fault,
            flags=batt.flags + power.flags,
            voltage_v=b.get("Voltage", NAN),
            current_a=b.get("Current", NAN),
            state_of_charge=soc / 100.0,
            temperature_k=b.get("Temperature", NAN),
            solar_power_w=p.get("SolarPower", NAN),
            load_power_w=p.get("LoadPower", NAN),
            load_switches=tuple(bool(int(switches) >> i & 1) for i in range(LOAD_SWITCH_COUNT))
            if finite(switches)
            else (),
        )

    def set_load_switch(self, index: int, on: bool) -> CommandResult:
        """Switch output ``index`` (0..7)."""
        if not isinstance(index, int) or not 0 <= index < LOAD_SWITCH_COUNT:
            return self._rejected(
                f"index={index!r}: expected an integer 0..{LOAD_SWITCH_COUNT - 1}"
            )
        signals = {"Action": 2, "SwitchIndex": index, "SwitchOn": int(bool(on))}
        checked = self._check(self.link.exchange("EPS_CMD", signals, "EPS_POWER"))
        result = self._result(checked)
        switches = checked.signals.get("Switches", NAN)
        if result.ok and finite(switches) and bool(int(switches) >> index & 1) != bool(on):
            return CommandResult(False, checked.t_s, Fault.DEVICE_ERROR, "switch did not change")
        return result
