"""Drivers of the devices the flight apps needed that SPEC.md §2 does not list by wire:
the micro-spine gripper (``hal.gripper.Gripper``) and the tether load pin
(``hal.tether.TetherSensor``), both over CAN with the messages of
``drivers/can/payload.dbc`` (same addressing, Counter and CRC-8 as ``bolas.dbc``; the
identifiers 0x600/0x610/0x700/0x710 are unused there, so both files share one bus).
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

from drivers.can.codec import CanCodec
from drivers.devices.can_common import NAN, CanDriver, Checked, finite
from drivers.link import Clock, LinkPolicy
from hal.gripper import GripperTelemetry
from hal.health import CommandResult
from hal.tether import TetherReading
from hal.transport import CanBus

PAYLOAD_DBC = Path(__file__).with_name("can") / "payload.dbc"
_QUERY, _ENGAGE, _RELEASE, _STEP = 0, 1, 2, 3


@cache
def payload_codec() -> CanCodec:
    """The codec of ``drivers/can/payload.dbc`` (loaded once per process)."""
    return CanCodec(PAYLOAD_DBC)


class GripperDriver(CanDriver):
    """``hal.gripper.Gripper`` over CAN (GRIPPER_CMD → GRIPPER_TLM)."""

    REPLIES = ("GRIPPER_TLM",)

    def __init__(
        self,
        bus: CanBus,
        node: int,
        clock: Clock,
        policy: LinkPolicy | None = None,
        configure_filters: bool = True,
    ) -> None:
        super().__init__(bus, node, clock, policy, configure_filters, payload_codec())

    def _telemetry(self, c: Checked) -> GripperTelemetry:
        s = c.signals
        return GripperTelemetry(
            t_s=c.t_s, valid=c.valid and bool(s), fault=c.fault, flags=c.flags,
            contact=bool(s.get("Contact", 0)), latched=bool(s.get("Latched", 0)),
            stepping=bool(s.get("Stepping", 0)), engaged_fraction=s.get("EngagedFraction", NAN),
            motor_current_a=s.get("MotorCurrent", NAN),
        )  # fmt: skip

    def _exchange(self, action: int, **args: float) -> Checked:
        return self._check(
            self.link.exchange("GRIPPER_CMD", {"Action": action, **args}, "GRIPPER_TLM"),
            fault_signals=("Fault",),
        )

    def engage(self) -> CommandResult:
        """Engage the spines."""
        return self._result(self._exchange(_ENGAGE))

    def release(self) -> CommandResult:
        """Retract the spines."""
        return self._result(self._exchange(_RELEASE))

    def step(self, turn_rad: float, length_m: float) -> CommandResult:
        """One crawl step: turn ``turn_rad`` about the surface normal, swing ``length_m``.

        Raises ValueError for a turn beyond ±π or a length outside the DBC's 0–0.255 m."""
        turn_deg = math.degrees(turn_rad)
        if not (math.isfinite(turn_deg) and -180.0 <= turn_deg <= 180.0):
            raise ValueError(f"turn_rad={turn_rad!r}: expected a finite angle within ±π")
        if not (math.isfinite(length_m) and 0.0 <= length_m <= 0.255):
            raise ValueError(f"length_m={length_m!r}: expected 0..0.255 m")
        return self._result(self._exchange(_STEP, Turn=turn_deg, StepLength=length_m))

    def read_telemetry(self) -> GripperTelemetry:
        """Contact, latch, crawl step under way, engaged fraction, motor current."""
        return self._telemetry(self._exchange(_QUERY))


class TetherSensorDriver(CanDriver):
    """``hal.tether.TetherSensor`` over CAN (TETHER_REQ → TETHER_TLM)."""

    REPLIES = ("TETHER_TLM",)

    def __init__(
        self,
        bus: CanBus,
        node: int,
        clock: Clock,
        policy: LinkPolicy | None = None,
        configure_filters: bool = True,
    ) -> None:
        super().__init__(bus, node, clock, policy, configure_filters, payload_codec())

    def read(self) -> TetherReading:
        """One tension sample."""
        c = self._check(
            self.link.exchange("TETHER_REQ", {}, "TETHER_TLM"), fault_signals=("Fault",)
        )
        s = c.signals
        tension = s.get("Tension", NAN)
        return TetherReading(
            t_s=c.t_s, valid=c.valid and bool(s) and finite(tension), fault=c.fault,
            flags=c.flags, tension_n=tension, deployed_length_m=s.get("DeployedLength", NAN),
        )  # fmt: skip
