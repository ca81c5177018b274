"""What the CAN drivers share: the link set-up and turning replies into readings."""

from __future__ import annotations

import math

from drivers.can.codec import CanCodec, DecodedFrame
from drivers.link import CanLink, Clock, LinkPolicy
from hal.health import CommandResult, DeviceHealth, Fault
from hal.transport import CanBus

NAN = float("nan")


class Checked:
    """A reply checked against the DBC ranges: ``signals`` with the flagged ones NaN.

    (A plain slotted class, not a frozen dataclass: one is built per exchange and the
    frozen ``__init__`` costs about twice as much; treat it as read-only.)
    """

    __slots__ = ("fault", "flags", "signals", "t_s")

    def __init__(
        self, t_s: float, signals: dict[str, float], flags: tuple[str, ...], fault: Fault
    ) -> None:
        self.t_s = t_s
        self.signals = signals
        self.flags = flags
        self.fault = fault

    def __repr__(self) -> str:
        return f"Checked(t_s={self.t_s!r}, signals={self.signals!r}, flags={self.flags!r}, " \
               f"fault={self.fault!r})"  # fmt: skip

    @property
    def valid(self) -> bool:
        """No flag and no fault."""
        return self.fault is Fault.NONE


class CanDriver:
    """Base of the CAN drivers: one ``CanLink`` to one node."""

    REPLIES: tuple[str, ...] = ()

    def __init__(
        self,
        bus: CanBus,
        node: int,
        clock: Clock,
        policy: LinkPolicy | None = None,
        configure_filters: bool = True,
        codec: CanCodec | None = None,
    ) -> None:
        self.link = CanLink(bus, node, clock, policy, self.REPLIES, codec, configure_filters)

    @property
    def health(self) -> DeviceHealth:
        """Link counters and state."""
        return self.link.health

    def _now(self) -> float:
        return self.link.tracker.clock()

    def _check(self, result: DecodedFrame | Fault, fault_signals: tuple[str, ...] = ()) -> Checked:
        """Range-check a reply (DBC [min|max]); NaN the flagged signals.

        ``fault_signals``: signals that, non-zero, mean the device reports an error.
        """
        if isinstance(result, Fault):
            return Checked(self._now(), {}, (), result)
        link = self.link
        t = link.tracker.health.last_reply_t_s
        signals = result.signals
        flags = link.codec.out_of_range(result.name, signals)
        fault = Fault.NONE
        if flags:
            signals = dict(signals)
            fault = Fault.OUT_OF_RANGE
            for f in flags:
                signals[f] = NAN
            self.link.tracker.flag(fault)
        else:
            for s in fault_signals:
                if signals.get(s, 0):
                    fault = Fault.DEVICE_ERROR
                    self.link.tracker.flag(fault)
                    break
        return Checked(t, signals, flags, fault)

    def _rejected(self, detail: str) -> CommandResult:
        return CommandResult(False, self._now(), Fault.REJECTED, detail)

    @staticmethod
    def _result(checked: Checked) -> CommandResult:
        """A command's outcome from its reply: ok when the device answered in range."""
        if checked.fault in (Fault.NONE, Fault.OUT_OF_RANGE):
            return CommandResult(True, checked.t_s)
        return CommandResult(False, checked.t_s, checked.fault)


def finite(value: float) -> bool:
    """``value`` is a finite number."""
    return isinstance(value, int | float) and math.isfinite(value)
