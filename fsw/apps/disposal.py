"""Disposal: two-step arm-and-inflate of the drag device, pressure verified, beacon on.

``ARM`` arms the valve (device state ARMED) and opens an arm window of
``ARM_WINDOW_S``; ``INFLATE`` opens the valve only while armed — without an arm, or after
the window has closed (the arm expires: ``ARM_EXPIRED`` and the valve is disarmed), it is
refused. After opening, the inflatable's pressure must reach ``MIN_PRESSURE_PA`` within
``VERIFY_TIMEOUT_S`` (``INFLATED``) or ``INFLATION_FAILED`` is raised. Either way the
radio beacon is switched on (period ``BEACON_PERIOD_S``) so the module can be tracked.
Inflating is irreversible, so ``INFLATE`` is critical: it runs only with the operator's
two-step arm at the link, or through the declared autonomy rule ``AUTO_INFLATE``
(:data:`Disposal.AUTONOMY`, exported in the dictionary): when the mission sequence itself
enters DISPOSAL (not a ground ``modes.SET_MODE``), ARM then, ``AUTO_DELAY_S`` later,
INFLATE — both through ``core.command``, verified and logged like ground commands. The
rule is on at boot and switched only by the critical ``SET_AUTO_INFLATE`` (a parameter
could be changed by a non-critical command).
"""

from __future__ import annotations

import math
from typing import ClassVar

from fsw.core.commands import Arg, AutonomyRule, CommandArgs, CommandError, NoArgs, command
from fsw.core.component import Component
from fsw.core.events import EventSpec, Severity
from fsw.core.executive import FlightCore
from fsw.core.modes import Mode
from fsw.core.parameters import ParameterSpec
from fsw.core.telemetry import TelemetrySpec, TlmType
from hal.devices.valve import InflatableValve, ValveState
from hal.packet_link import PacketLink


class AutonomyArgs(CommandArgs):
    enabled: bool = Arg(description="switch the AUTO_INFLATE rule on or off")


class Disposal(Component):
    """The drag device (see module docstring)."""

    NAME = "disposal"
    ID = 0x26
    DESCRIPTION = "arm-and-inflate of the drag device, pressure check, beacon"
    AUTONOMY: ClassVar[dict[str, AutonomyRule]] = {
        "AUTO_INFLATE": AutonomyRule(
            ("disposal.INFLATE",),
            "disposal.SET_AUTO_INFLATE",
            "when the mission sequence (not a ground command) enters DISPOSAL: ARM, then "
            "INFLATE after AUTO_DELAY_S",
        )
    }

    ARM_WINDOW_S = ParameterSpec(1, 30.0, ge=0.1, le=3600.0, units="s")
    MIN_PRESSURE_PA = ParameterSpec(
        2, 0.05, ge=0.0, le=1e6, units="Pa", description="half benzoic acid p_vap at 298 K"
    )
    VERIFY_TIMEOUT_S = ParameterSpec(3, 180.0, ge=0.1, le=3600.0, units="s")
    BEACON_PERIOD_S = ParameterSpec(4, 10.0, ge=1.0, le=3600.0, units="s")
    AUTO_DELAY_S = ParameterSpec(6, 2.0, ge=0.0, le=600.0, units="s")
    PERIOD_S = ParameterSpec(7, 1.0, ge=0.0, le=60.0, units="s")

    PRESSURE = TelemetrySpec(1, TlmType.F64, "Pa", "inflatable pressure")
    VALVE_STATE = TelemetrySpec(2, TlmType.STR, "", "valve state")
    ARMED = TelemetrySpec(3, TlmType.BOOL, "", "inflation armed")
    INFLATED_FLAG = TelemetrySpec(4, TlmType.BOOL, "", "inflation verified by pressure")
    BEACON_ON = TelemetrySpec(5, TlmType.BOOL, "", "beacon switched on")

    ARMED_EVT = EventSpec(1, Severity.INFO, "inflation armed for {window_s:.0f} s")
    ARM_EXPIRED = EventSpec(2, Severity.WARNING, "inflation arm expired after {window_s:.0f} s")
    VALVE_OPENED = EventSpec(3, Severity.INFO, "valve open: inflating")
    INFLATED = EventSpec(4, Severity.INFO, "inflated: {pressure_pa:.1f} Pa")
    INFLATION_FAILED = EventSpec(5, Severity.ERROR, "inflation not verified: {pressure_pa} Pa")
    BEACON = EventSpec(6, Severity.INFO, "beacon on every {period_s:.0f} s")
    REFUSED = EventSpec(7, Severity.WARNING, "inflate refused: {reason}")
    AUTONOMY_SET = EventSpec(8, Severity.WARNING, "autonomy rule AUTO_INFLATE enabled={enabled}")

    AUTO_INFLATE = TelemetrySpec(6, TlmType.BOOL, "", "autonomy rule AUTO_INFLATE on")

    def __init__(
        self, core: FlightCore, valve: InflatableValve | None, link: PacketLink | None = None
    ) -> None:
        super().__init__(core.services)
        self.core = core
        self.valve = valve
        self.link = link
        self.armed_at: float | None = None
        self.opened_at: float | None = None
        self.inflated = False
        self.verified = False
        self.beacon_on = False
        self.pressure_pa = math.nan
        self._auto_armed_at: float | None = None
        self._last = -math.inf
        self.auto_inflate = True
        #: DISPOSAL was entered by the mission sequence (the rule may fire), not commanded
        self._autonomous_entry = False
        core.modes.on_change(self._mode_changed)

    def _mode_changed(self, old: Mode, new: Mode) -> None:
        if new is Mode.DISPOSAL:
            self._autonomous_entry = not self.core.modes.last_change_commanded

    @command(4, AutonomyArgs, critical=True)
    def set_auto_inflate(self, args: AutonomyArgs) -> str:
        """Switch the AUTO_INFLATE autonomy rule on or off (critical: two-step arm)."""
        self.auto_inflate = bool(args.enabled)
        self.set_tlm(self.AUTO_INFLATE, self.auto_inflate)
        self.emit(self.AUTONOMY_SET, enabled=self.auto_inflate)
        return f"AUTO_INFLATE {'on' if self.auto_inflate else 'off'}"

    def _now(self) -> float:
        return self.clock.now_ns() * 1e-9

    def _device(self) -> InflatableValve:
        if self.valve is None:
            raise CommandError("no inflatable valve on this module")
        return self.valve

    @command(1, NoArgs)
    def arm(self, args: NoArgs) -> str:
        """Step 1: arm the inflation (valve ARMED) for ARM_WINDOW_S."""
        result = self._device().arm()
        if not result.ok:
            raise CommandError(f"valve arm: {result.fault.value} {result.detail}".strip())
        self.armed_at = self._now()
        self.set_tlm(self.ARMED, True)
        self.emit(self.ARMED_EVT, window_s=self.param(self.ARM_WINDOW_S))
        return "armed"

    def autonomy_enabled(self, rule: str) -> bool:
        """AUTO_INFLATE is on while ``SET_AUTO_INFLATE`` last said so (on at boot)."""
        return rule == "AUTO_INFLATE" and self.auto_inflate

    @command(2, NoArgs, critical=True, irreversible=True)
    def inflate(self, args: NoArgs) -> str:
        """Step 2: open the valve (only within the arm window)."""
        valve = self._device()
        self._expire()
        if self.armed_at is None:
            self.emit(self.REFUSED, reason="not armed")
            raise CommandError("inflate refused: not armed (send disposal.ARM first)")
        result = valve.open()
        if not result.ok:
            self.emit(self.REFUSED, reason=result.fault.value)
            raise CommandError(f"valve open: {result.fault.value} {result.detail}".strip())
        self.armed_at = None
        self.opened_at = self._now()
        self.inflated = True
        self.set_tlm(self.ARMED, False)
        self.emit(self.VALVE_OPENED)
        return "valve open"

    @command(3, NoArgs)
    def close_valve(self, args: NoArgs) -> str:
        """Close (and disarm) the valve."""
        result = self._device().close()
        if not result.ok:
            raise CommandError(f"valve close: {result.fault.value}")
        self.armed_at = None
        self.set_tlm(self.ARMED, False)
        return "closed"

    def _expire(self) -> None:
        if self.armed_at is None:
            return
        window = self.param(self.ARM_WINDOW_S)
        if self._now() - self.armed_at > window:
            self.armed_at = None
            self.set_tlm(self.ARMED, False)
            self.emit(self.ARM_EXPIRED, window_s=window)
            if self.valve is not None:
                self.valve.disarm()

    def _beacon(self) -> None:
        if self.beacon_on or self.link is None:
            return
        payload = f"BOLAS m{self.core.config.module_id} DISPOSAL inflated={int(self.verified)}"
        period = self.param(self.BEACON_PERIOD_S)
        if self.link.set_beacon(True, period, payload.encode()).ok:
            self.beacon_on = True
            self.set_tlm(self.BEACON_ON, True)
            self.emit(self.BEACON, period_s=period)

    def step(self) -> None:
        """Arm expiry, automatic sequence, pressure verification, beacon."""
        if self.valve is None:
            return
        now = self._now()
        self._expire()
        in_disposal = self.core.modes.mode is Mode.DISPOSAL
        if in_disposal and self.auto_inflate and self._autonomous_entry and not self.inflated:
            if self._auto_armed_at is None:
                self._auto_armed_at = now
                self.core.command(f"{self.name}.ARM")
            elif now - self._auto_armed_at >= self.param(self.AUTO_DELAY_S) and not (
                self.core.command(f"{self.name}.INFLATE", authority="autonomy:AUTO_INFLATE").ok
            ):
                self._auto_armed_at = None  # try the two steps again
        if not (self.inflated or in_disposal) or now - self._last < self.param(self.PERIOD_S):
            return
        self._last = now
        t = self.valve.read_telemetry()
        if t.valid:
            self.pressure_pa = t.pressure_pa
            self.set_tlm(self.PRESSURE, t.pressure_pa)
            self.set_tlm(self.VALVE_STATE, ValveState(t.state).name)
        if self.opened_at is not None and not self.verified:
            if t.valid and t.pressure_pa >= self.param(self.MIN_PRESSURE_PA):
                self.verified = True
                self.set_tlm(self.INFLATED_FLAG, True)
                self.emit(self.INFLATED, pressure_pa=t.pressure_pa)
                self._beacon()
            elif now - self.opened_at > self.param(self.VERIFY_TIMEOUT_S):
                self.emit(self.INFLATION_FAILED, pressure_pa=self.pressure_pa)
                self.opened_at = None
                self._beacon()
