"""Reaction wheel driver (CAN: WHEEL_CMD / WHEEL_LIM → WHEEL_TLM, node = wheel index)."""

from __future__ import annotations

from drivers.can.codec import CanCodec
from drivers.devices.can_common import NAN, CanDriver, Checked, finite
from drivers.link import Clock, LinkPolicy
from hal.devices.wheel import WheelMode, WheelTelemetry
from hal.health import CommandResult
from hal.transport import CanBus

_QUERY = 3
_MODES = {int(m): m for m in WheelMode}


def _mode(value: float) -> WheelMode:
    """The wheel mode of a telemetry value (IDLE when flagged NaN)."""
    if not finite(value):
        return WheelMode.IDLE
    m = int(value)
    return _MODES[m] if m in _MODES else WheelMode(m)  # (an unknown value raises, as before)


class ReactionWheelDriver(CanDriver):
    """``hal.devices.ReactionWheel`` over CAN.

    Setpoints beyond the driver's limits (``max_speed_radps``, ``max_torque_nm``, set by
    ``set_limits``) are rejected before sending (``Fault.REJECTED``), so a bad command
    changes nothing. Every command's reply is telemetry; ``last_telemetry`` keeps it.
    """

    REPLIES = ("WHEEL_TLM",)

    def __init__(
        self,
        bus: CanBus,
        node: int,
        clock: Clock,
        policy: LinkPolicy | None = None,
        configure_filters: bool = True,
        codec: CanCodec | None = None,
        max_speed_radps: float = 600.0,
        max_torque_nm: float = 0.002,
    ) -> None:
        super().__init__(bus, node, clock, policy, configure_filters, codec)
        self.max_speed_radps = max_speed_radps
        self.max_torque_nm = max_torque_nm
        self.last_telemetry: WheelTelemetry | None = None

    def _exchange(self, request: str, signals: dict[str, float]) -> Checked:
        checked = self._check(self.link.exchange(request, signals, "WHEEL_TLM"))
        self.last_telemetry = self._telemetry(checked)
        return checked

    @staticmethod
    def _telemetry(c: Checked) -> WheelTelemetry:
        s = c.signals
        if not s:
            return WheelTelemetry(t_s=c.t_s, valid=False, fault=c.fault)
        mode = s.get("Mode", NAN)
        return WheelTelemetry(
            t_s=c.t_s,
            valid=c.valid,
            fault=c.fault,
            flags=c.flags,
            speed_radps=s["Speed"],
            current_a=s["Current"],
            torque_cmd_nm=s["TorqueCmd"],
            mode=_mode(mode),
            speed_limited=bool(s["SpeedLimited"]),
            torque_limited=bool(s["TorqueLimited"]),
        )

    def set_speed_radps(self, speed_radps: float) -> CommandResult:
        """Speed mode at ``speed_radps`` (|value| ≤ ``max_speed_radps``)."""
        if not finite(speed_radps) or abs(speed_radps) > self.max_speed_radps:
            return self._rejected(
                f"speed_radps={speed_radps!r}: expected a finite value within "
                f"±{self.max_speed_radps} rad/s"
            )
        return self._result(
            self._exchange("WHEEL_CMD", {"Mode": WheelMode.SPEED, "SpeedSetpoint": speed_radps})
        )

    def set_torque_nm(self, torque_nm: float) -> CommandResult:
        """Torque mode at ``torque_nm`` (|value| ≤ ``max_torque_nm``)."""
        if not finite(torque_nm) or abs(torque_nm) > self.max_torque_nm:
            return self._rejected(
                f"torque_nm={torque_nm!r}: expected a finite value within ±{self.max_torque_nm} N·m"
            )
        return self._result(
            self._exchange("WHEEL_CMD", {"Mode": WheelMode.TORQUE, "TorqueSetpoint": torque_nm})
        )

    def idle(self) -> CommandResult:
        """Motor off."""
        return self._result(self._exchange("WHEEL_CMD", {"Mode": WheelMode.IDLE}))

    def set_limits(self, max_speed_radps: float, max_torque_nm: float) -> CommandResult:
        """Controller limits; on success the driver checks later setpoints against them."""
        if not finite(max_speed_radps) or not 0.0 < max_speed_radps <= 6000.0:
            return self._rejected(f"max_speed_radps={max_speed_radps!r}: expected 0 < v ≤ 6000")
        if not finite(max_torque_nm) or not 0.0 < max_torque_nm <= 0.065:
            return self._rejected(f"max_torque_nm={max_torque_nm!r}: expected 0 < v ≤ 0.065")
        result = self._result(
            self._exchange("WHEEL_LIM", {"MaxSpeed": max_speed_radps, "MaxTorque": max_torque_nm})
        )
        if result.ok:
            self.max_speed_radps, self.max_torque_nm = max_speed_radps, max_torque_nm
        return result

    def read_telemetry(self) -> WheelTelemetry:
        """Query telemetry (the mode and setpoint are left unchanged)."""
        self._exchange("WHEEL_CMD", {"Mode": _QUERY})
        assert self.last_telemetry is not None
        return self.last_telemetry
