"""Nozzle chip driver (CAN: NOZZLE_CMD → NOZZLE_TLM)."""

from __future__ import annotations

from drivers.can.codec import CanCodec
from drivers.devices.can_common import NAN, CanDriver, Checked, finite
from drivers.link import Clock, LinkPolicy
from hal.devices.nozzle import NOZZLE_COUNT, NozzleTelemetry
from hal.health import CommandResult
from hal.transport import CanBus

MAX_PULSE_S = 6.5535
_QUERY, _FIRE, _HEATER = 0, 1, 2


class NozzleDriver(CanDriver):
    """``hal.devices.NozzleChip`` over CAN. ``fire`` rejects masks outside 1..15 and
    pulses outside (0, 6.5535] s (the wire's range, 0.1 ms steps)."""

    REPLIES = ("NOZZLE_TLM",)

    def __init__(
        self,
        bus: CanBus,
        node: int,
        clock: Clock,
        policy: LinkPolicy | None = None,
        configure_filters: bool = True,
        codec: CanCodec | None = None,
    ) -> None:
        super().__init__(bus, node, clock, policy, configure_filters, codec)
        self._heater_on = False
        self._setpoint_k = 293.15

    def _telemetry(self, c: Checked) -> NozzleTelemetry:
        s = c.signals
        return NozzleTelemetry(
            t_s=c.t_s,
            valid=c.valid and bool(s),
            fault=c.fault,
            flags=c.flags,
            chamber_pressure_pa=s.get("ChamberPressure", NAN),
            temperature_k=s.get("Temperature", NAN),
            heater_on=bool(s.get("HeaterOn", 0)),
            firing_mask=int(s["FiringMask"]) if finite(s.get("FiringMask", NAN)) else 0,
            pulses_fired=int(s["PulsesFired"]) if finite(s.get("PulsesFired", NAN)) else 0,
        )

    def _exchange(self, signals: dict[str, float]) -> Checked:
        base = {"HeaterOn": int(self._heater_on), "HeaterSetpoint": self._setpoint_k}
        return self._check(
            self.link.exchange("NOZZLE_CMD", {**base, **signals}, "NOZZLE_TLM"),
            fault_signals=("Fault",),
        )

    def fire(self, mask: int, pulse_s: float) -> CommandResult:
        """Open nozzles ``mask`` for ``pulse_s`` seconds."""
        if not isinstance(mask, int) or not 1 <= mask < (1 << NOZZLE_COUNT):
            return self._rejected(f"mask={mask!r}: expected an integer 1..15 (bits = nozzles)")
        if not finite(pulse_s) or not 0.0 < pulse_s <= MAX_PULSE_S:
            return self._rejected(f"pulse_s={pulse_s!r}: expected 0 < pulse_s ≤ {MAX_PULSE_S} s")
        return self._result(
            self._exchange({"Action": _FIRE, "FireMask": mask, "PulseDuration": pulse_s})
        )

    def set_heater(self, on: bool, setpoint_k: float) -> CommandResult:
        """Heater thermostat."""
        if not finite(setpoint_k) or not 200.0 <= setpoint_k <= 400.0:
            return self._rejected(f"setpoint_k={setpoint_k!r}: expected 200..400 K")
        result = self._result(
            self._exchange({"Action": _HEATER, "HeaterOn": int(on), "HeaterSetpoint": setpoint_k})
        )
        if result.ok:
            self._heater_on, self._setpoint_k = bool(on), setpoint_k
        return result

    def read_telemetry(self) -> NozzleTelemetry:
        """Pressure, temperature, heater, firing state."""
        return self._telemetry(self._exchange({"Action": _QUERY}))
