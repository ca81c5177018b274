"""Power: state of charge, load shedding by priority, SAFE on low battery.

Every ``PERIOD_S`` the battery/EPS is read. Each load switch ``i`` (0..7) has a shedding
threshold ``SHED_SOC_i`` (state of charge, 0..1; 0 = never shed). A switch is turned off
when the state of charge falls below its threshold and back on when it rises above
threshold + ``HYSTERESIS`` — so loads go off in decreasing order of their thresholds
(the lowest-priority load has the highest threshold) and come back in the reverse order.
Below ``SAFE_SOC`` the module is put in SAFE (``LOW_BATTERY`` event); an invalid battery
reading for ``STALE_S`` counts as low battery too (no power knowledge: be safe).

Default allocation *(assumed)*: 0 flight computer, 1 UHF radio (never shed), 2 vision
board (0.35), 3 nozzle heater (0.30), 4 reaction wheels (0.25), 5 magnetorquers (0.20),
6 gripper (0.0: holds the latch), 7 spare (0.40).
"""

from __future__ import annotations

import math

from fsw.core.commands import Arg, CommandArgs, CommandError, command
from fsw.core.component import Component
from fsw.core.events import EventSpec, Severity
from fsw.core.executive import FlightCore
from fsw.core.modes import Mode
from fsw.core.parameters import ParameterSpec
from fsw.core.telemetry import Limits, TelemetrySpec, TlmType
from hal.devices.battery import LOAD_SWITCH_COUNT, Battery

_DEFAULT_SHED = (0.0, 0.0, 0.35, 0.30, 0.25, 0.20, 0.0, 0.40)


class SwitchArgs(CommandArgs):
    index: int = Arg(ge=0, le=LOAD_SWITCH_COUNT - 1, description="load switch")
    on: bool = Arg(description="on or off")


def _shed_specs() -> dict[str, ParameterSpec]:
    return {
        f"SHED_SOC_{i}": ParameterSpec(
            10 + i, _DEFAULT_SHED[i], ge=0.0, le=1.0, description=f"shed switch {i} below"
        )
        for i in range(LOAD_SWITCH_COUNT)
    }


class Power(Component):
    """Battery monitoring and load management (see module docstring)."""

    NAME = "power"
    ID = 0x22
    DESCRIPTION = "state of charge, load shedding, SAFE on low battery"

    PERIOD_S = ParameterSpec(1, 1.0, ge=0.0, le=60.0, units="s")
    SAFE_SOC = ParameterSpec(2, 0.15, ge=0.0, le=1.0, description="SAFE below this SoC")
    HYSTERESIS = ParameterSpec(3, 0.05, ge=0.0, le=0.5)
    STALE_S = ParameterSpec(4, 30.0, ge=0.0, le=3600.0, units="s")
    locals().update(_shed_specs())

    SOC = TelemetrySpec(1, TlmType.F64, "", "state of charge", Limits(red_low=0.1, yellow_low=0.25))
    VOLTAGE = TelemetrySpec(2, TlmType.F64, "V", "battery voltage")
    CURRENT = TelemetrySpec(3, TlmType.F64, "A", "battery current (+ charging)")
    SOLAR_W = TelemetrySpec(4, TlmType.F64, "W", "solar input")
    LOAD_W = TelemetrySpec(5, TlmType.F64, "W", "switched load power")
    SWITCHES = TelemetrySpec(6, TlmType.U64, "", "load switch states (bit i = switch i)")
    SHED = TelemetrySpec(7, TlmType.U64, "", "switches off because of shedding (bits)")

    LOAD_SHED = EventSpec(1, Severity.WARNING, "load {index} shed at SoC {soc:.3f}")
    LOAD_RESTORED = EventSpec(2, Severity.INFO, "load {index} restored at SoC {soc:.3f}")
    LOW_BATTERY = EventSpec(3, Severity.ERROR, "low battery ({why}): SAFE")
    SWITCH_FAILED = EventSpec(4, Severity.WARNING, "load switch {index} failed: {reason}")

    def __init__(self, core: FlightCore, battery: Battery | None) -> None:
        super().__init__(core.services)
        self.core = core
        self.battery = battery
        self.soc = math.nan
        self.shed = 0  # bit i: switch i is off because of shedding
        self.commanded_off = 0  # bit i: switched off by command (not restored by us)
        self._last = -math.inf
        self._last_valid = -math.inf
        self._booted_at: float | None = None

    def threshold(self, index: int) -> float:
        """Shedding threshold of switch ``index`` (state of charge)."""
        return self.services.parameters.get(f"{self.name}.SHED_SOC_{index}")

    @command(1, SwitchArgs)
    def set_switch(self, args: SwitchArgs) -> str:
        """Switch a load on or off by hand (a load switched off stays off)."""
        if self.battery is None:
            raise CommandError("no battery/EPS on this module")
        result = self.battery.set_load_switch(args.index, args.on)
        if not result.ok:
            raise CommandError(f"switch {args.index}: {result.fault.value} {result.detail}")
        bit = 1 << args.index
        self.commanded_off = self.commanded_off & ~bit if args.on else self.commanded_off | bit
        return f"switch {args.index} {'on' if args.on else 'off'}"

    def _switch(self, index: int, on: bool) -> bool:
        assert self.battery is not None
        result = self.battery.set_load_switch(index, on)
        if not result.ok:
            self.emit(self.SWITCH_FAILED, index=index, reason=result.fault.value)
        return result.ok

    def manage(self, soc: float) -> None:
        """Shed / restore loads for state of charge ``soc`` (in threshold order)."""
        hyst = self.param(self.HYSTERESIS)
        order = sorted(range(LOAD_SWITCH_COUNT), key=lambda i: (-self.threshold(i), i))
        for i in order:
            th = self.threshold(i)
            bit = 1 << i
            if th <= 0.0 or self.commanded_off & bit:
                continue
            if not self.shed & bit and soc < th and self._switch(i, False):
                self.shed |= bit
                self.emit(self.LOAD_SHED, index=i, soc=soc)
        for i in reversed(order):
            th = self.threshold(i)
            bit = 1 << i
            if self.shed & bit and soc > th + hyst and self._switch(i, True):
                self.shed &= ~bit
                self.emit(self.LOAD_RESTORED, index=i, soc=soc)
        self.set_tlm(self.SHED, self.shed)

    def _low(self, why: str) -> None:
        if self.core.modes.mode is not Mode.SAFE:
            self.emit(self.LOW_BATTERY, why=why)
            self.core.modes.request(Mode.SAFE, f"power: {why}")

    def step(self) -> None:
        """Read the battery every ``PERIOD_S`` and act."""
        if self.battery is None:
            return
        now = self.clock.now_ns() * 1e-9
        if self._booted_at is None:
            self._booted_at = self._last_valid = now
        if now - self._last < self.param(self.PERIOD_S):
            return
        self._last = now
        t = self.battery.read_telemetry()
        if not t.valid:
            if now - self._last_valid >= self.param(self.STALE_S):
                self._low(f"no valid battery reading for {now - self._last_valid:.0f} s")
            return
        self._last_valid = now
        self.soc = t.state_of_charge
        self.set_tlm(self.SOC, t.state_of_charge)
        self.set_tlm(self.VOLTAGE, t.voltage_v)
        self.set_tlm(self.CURRENT, t.current_a)
        self.set_tlm(self.SOLAR_W, t.solar_power_w)
        self.set_tlm(self.LOAD_W, t.load_power_w)
        self.set_tlm(self.SWITCHES, sum(1 << i for i, on in enumerate(t.load_switches) if on))
        self.manage(t.state_of_charge)
        if t.state_of_charge < self.param(self.SAFE_SOC):
            self._low(f"SoC {t.state_of_charge:.3f} < {self.param(self.SAFE_SOC)}")
