"""Inflatable valve driver (CAN: VALVE_CMD → VALVE_TLM)."""

from __future__ import annotations

from drivers.devices.can_common import NAN, CanDriver, Checked, finite
from hal.devices.valve import ValveState, ValveTelemetry
from hal.health import CommandResult, Fault

#: Key that arm and open must carry (guards against a corrupted or stray command).
ARM_KEY = 0xA55A
_QUERY, _ARM, _DISARM, _OPEN, _CLOSE = range(5)


class ValveDriver(CanDriver):
    """``hal.devices.InflatableValve`` over CAN. A command the device refuses (wrong
    state: open without arm) comes back ``ok=False`` with ``Fault.DEVICE_ERROR``."""

    REPLIES = ("VALVE_TLM",)

    def _telemetry(self, c: Checked) -> ValveTelemetry:
        s = c.signals
        state = s.get("State", NAN)
        return ValveTelemetry(
            t_s=c.t_s,
            valid=c.valid and bool(s),
            fault=c.fault,
            flags=c.flags,
            state=ValveState(int(state)) if finite(state) else ValveState.CLOSED,
            pressure_pa=s.get("Pressure", NAN),
        )

    def _command(self, action: int) -> CommandResult:
        key = ARM_KEY if action in (_ARM, _OPEN) else 0
        checked = self._check(
            self.link.exchange("VALVE_CMD", {"Action": action, "ArmKey": key}, "VALVE_TLM"),
            fault_signals=("Rejected",),
        )
        if checked.fault is Fault.DEVICE_ERROR:
            return CommandResult(False, checked.t_s, Fault.DEVICE_ERROR, "valve refused command")
        return self._result(checked)

    def arm(self) -> CommandResult:
        """CLOSED → ARMED."""
        return self._command(_ARM)

    def disarm(self) -> CommandResult:
        """ARMED → CLOSED."""
        return self._command(_DISARM)

    def open(self) -> CommandResult:
        """ARMED → OPEN."""
        return self._command(_OPEN)

    def close(self) -> CommandResult:
        """Any → CLOSED."""
        return self._command(_CLOSE)

    def read_telemetry(self) -> ValveTelemetry:
        """State and pressure."""
        return self._telemetry(
            self._check(self.link.exchange("VALVE_CMD", {"Action": _QUERY}, "VALVE_TLM"))
        )
