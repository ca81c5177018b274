"""Telecommand authentication and acceptance on the module (CCSDS SDLS in spirit).

* **Tag**: HMAC-SHA256 with the destination module's key over the primary header, the
  PUS secondary header, the security header and the payload, truncated to
  :data:`~drivers.ccsds.packets.TAG_LEN` = 16 bytes (128 bit); compared in constant time.
* **Anti-replay**: a 64-bit sequence number per module key, checked against a sliding
  window (the RFC 4303 / IPsec scheme): a number above the highest seen is accepted and
  slides the window; one inside the window is accepted once if not yet seen (so a few
  packets re-ordered by the link still pass); one seen before is REPLAYED; one older than
  the window is STALE. The window moves only after the tag has verified, so forged
  packets cannot push it.
* **Destination**: the APID and the SPI must both name this module.
* **Critical commands**: an opcode in ``critical_opcodes`` runs only after an authenticated
  arm (TC[8,200]) for the same opcode and the same arguments (8-byte SHA-256 digest),
  and only within ``arm_window_s`` of the arm, measured on the caller's clock; an arm is
  used once. Critical commands may not be placed in a time-based schedule.

Every rejection is a :class:`Rejected` with a :class:`RejectReason`, counted in
:attr:`TelecommandAcceptor.counters`; a rejected command has no effect on anything (the
acceptor's state changes only as written above). The acceptor is pure: no I/O, no
import of the flight software; the flight side turns a rejection into an event.
"""

from __future__ import annotations

import enum
import hashlib
import hmac
from collections import Counter
from dataclasses import dataclass, field

from drivers.ccsds.errors import DecodeError, DecodeReason
from drivers.ccsds.packets import TAG_LEN, TcPacket, module_apid, parse_tc
from drivers.ccsds.pus import (
    ArmRequest,
    FunctionCall,
    ScheduleInsert,
    TcPayload,
    args_digest,
    decode_tc_payload,
)

MIN_KEY_LEN = 16
DEFAULT_WINDOW = 64
DEFAULT_ARM_WINDOW_S = 30.0


def compute_tag(key: bytes, data: bytes, tag_len: int = TAG_LEN) -> bytes:
    """HMAC-SHA256(key, data) truncated to ``tag_len`` bytes (SDLS-style MAC)."""
    if len(key) < MIN_KEY_LEN:
        raise ValueError(f"key of {len(key)} B is shorter than {MIN_KEY_LEN} B")
    if not 8 <= tag_len <= 32:
        raise ValueError(f"tag_len={tag_len} must be 8..32 B")
    return hmac.new(bytes(key), bytes(data), hashlib.sha256).digest()[:tag_len]


class RejectReason(enum.Enum):
    MALFORMED = "malformed"  #: does not parse as an authenticated PUS TC
    WRONG_DESTINATION = "wrong_destination"  #: APID or SPI names another module
    BAD_TAG = "bad_tag"  #: MAC does not verify with this module's key
    REPLAYED = "replayed"  #: sequence number already accepted
    STALE = "stale"  #: sequence number older than the anti-replay window
    UNSUPPORTED = "unsupported"  #: (service, subtype) not a telecommand we take
    BAD_PAYLOAD = "bad_payload"  #: authenticated, but the payload does not parse
    NOT_ARMED = "not_armed"  #: critical command without a matching arm
    ARM_EXPIRED = "arm_expired"  #: critical command after the arm window closed
    CRITICAL_IN_SCHEDULE = "critical_in_schedule"  #: critical opcode in a TC[11,4]


#: PUS TM[1,2] failure code of each rejection (stable: append only)
FAILURE_CODES: dict[RejectReason, int] = {r: i + 1 for i, r in enumerate(RejectReason)}


@dataclass(frozen=True, slots=True)
class Accepted:
    """An authenticated, fresh, well-formed command for this module: execute it."""

    packet: TcPacket
    command: TcPayload


@dataclass(frozen=True, slots=True)
class Rejected:
    """A command that must have no effect; ``detail`` says why, for the event text."""

    reason: RejectReason
    detail: str
    packet: TcPacket | None = None
    decode_reason: DecodeReason | None = None


class ReplayWindow:
    """Sliding anti-replay window over 64-bit sequence numbers (RFC 4303 §3.4.3 style).

    ``highest`` is the largest number accepted so far (-1 before the first); bit ``k`` of
    ``_seen`` says ``highest - k`` has been accepted.
    """

    def __init__(self, size: int = DEFAULT_WINDOW, highest: int = -1) -> None:
        if not 1 <= size <= 4096:
            raise ValueError(f"window size={size} must be 1..4096")
        self.size = size
        self.highest = highest
        self._seen = 1 if highest >= 0 else 0

    def check(self, seq: int) -> RejectReason | None:
        """``None`` if ``seq`` would be accepted, else REPLAYED or STALE. Changes nothing."""
        if seq > self.highest:
            return None
        offset = self.highest - seq
        if offset >= self.size:
            return RejectReason.STALE
        if self._seen >> offset & 1:
            return RejectReason.REPLAYED
        return None

    def commit(self, seq: int) -> None:
        """Mark ``seq`` accepted (call only after :meth:`check` returned ``None``)."""
        if seq > self.highest:
            shift = seq - self.highest
            self._seen = ((self._seen << shift) | 1) & ((1 << self.size) - 1)
            self.highest = seq
        else:
            self._seen |= 1 << (self.highest - seq)


@dataclass(slots=True)
class _Arm:
    opcode: int
    digest: bytes
    t_s: float


@dataclass(slots=True)
class TelecommandAcceptor:
    """The module's gate for telecommands: ``accept(raw, now_s)`` → Accepted | Rejected.

    ``module``: this module's number; ``key``: its HMAC key (>= 16 B);
    ``critical_opcodes``: opcodes that need arm-then-execute; ``now_s`` in ``accept`` is
    the caller's clock (flight clock on board, simulated time in SITL).
    """

    module: int
    key: bytes
    critical_opcodes: frozenset[int] = frozenset()
    window: int = DEFAULT_WINDOW
    arm_window_s: float = DEFAULT_ARM_WINDOW_S
    tag_len: int = TAG_LEN
    counters: Counter[RejectReason] = field(default_factory=Counter)
    accepted: int = 0
    _replay: ReplayWindow = field(init=False)
    _armed: _Arm | None = field(init=False, default=None)
    _apid: int = field(init=False)

    def __post_init__(self) -> None:
        self._apid = module_apid(self.module)
        if len(self.key) < MIN_KEY_LEN:
            raise ValueError(f"key for module {self.module} is {len(self.key)} B, need >= 16")
        if not self.arm_window_s > 0:
            raise ValueError(f"arm_window_s={self.arm_window_s} must be > 0")
        self.critical_opcodes = frozenset(self.critical_opcodes)
        self._replay = ReplayWindow(self.window)

    @property
    def highest_sequence(self) -> int:
        """Largest sequence number accepted so far (-1 if none)."""
        return self._replay.highest

    @property
    def armed_opcode(self) -> int | None:
        return None if self._armed is None else self._armed.opcode

    def _reject(
        self,
        reason: RejectReason,
        detail: str,
        packet: TcPacket | None = None,
        decode_reason: DecodeReason | None = None,
    ) -> Rejected:
        self.counters[reason] += 1
        return Rejected(reason, detail, packet, decode_reason)

    def accept(self, raw: bytes, now_s: float) -> Accepted | Rejected:
        """Check one received telecommand packet (the bytes a KISS frame carried)."""
        try:
            packet = parse_tc(raw, authenticated=True, tag_len=self.tag_len)
        except DecodeError as error:
            return self._reject(RejectReason.MALFORMED, str(error), None, error.reason)
        if packet.apid != self._apid or packet.spi != self.module:
            return self._reject(
                RejectReason.WRONG_DESTINATION,
                f"APID {packet.apid} / SPI {packet.spi}, this is module {self.module}",
                packet,
            )
        expected = compute_tag(self.key, packet.signed, self.tag_len)
        if not hmac.compare_digest(expected, packet.mac):
            return self._reject(RejectReason.BAD_TAG, "MAC does not verify", packet)
        assert packet.sequence_number is not None
        stale = self._replay.check(packet.sequence_number)
        if stale is not None:
            return self._reject(
                stale,
                f"sequence {packet.sequence_number}, highest {self._replay.highest}, "
                f"window {self._replay.size}",
                packet,
            )
        # Authentic and fresh: from here on the sequence number is used up.
        self._replay.commit(packet.sequence_number)
        try:
            command = decode_tc_payload(packet.service, packet.subtype, packet.payload)
        except DecodeError as error:
            reason = (
                RejectReason.UNSUPPORTED
                if error.reason == DecodeReason.UNKNOWN_SERVICE
                else RejectReason.BAD_PAYLOAD
            )
            return self._reject(reason, str(error), packet, error.reason)
        verdict = self._two_step(command, now_s)
        if verdict is not None:
            return self._reject(verdict[0], verdict[1], packet)
        self.accepted += 1
        return Accepted(packet, command)

    def _two_step(self, command: TcPayload, now_s: float) -> tuple[RejectReason, str] | None:
        if isinstance(command, ArmRequest):
            self._armed = _Arm(command.opcode, command.args_digest, now_s)
            return None
        if isinstance(command, ScheduleInsert):
            for activity in command.activities:
                inner = activity.tc
                if inner.service == 8 and len(inner.payload) >= 4:
                    opcode = int.from_bytes(inner.payload[:4], "big")
                    if opcode in self.critical_opcodes:
                        return RejectReason.CRITICAL_IN_SCHEDULE, f"opcode {opcode} is critical"
            return None
        if not isinstance(command, FunctionCall) or command.opcode not in self.critical_opcodes:
            return None
        armed, self._armed = self._armed, None  # an arm is used (or lost) by the next try
        if armed is None or armed.opcode != command.opcode:
            return RejectReason.NOT_ARMED, f"opcode {command.opcode} is critical and not armed"
        if armed.digest != args_digest(command.args_bytes):
            return RejectReason.NOT_ARMED, f"opcode {command.opcode} armed with other arguments"
        if not 0.0 <= now_s - armed.t_s <= self.arm_window_s:
            return (
                RejectReason.ARM_EXPIRED,
                f"armed at {armed.t_s} s, now {now_s} s, window {self.arm_window_s} s",
            )
        return None

    def counters_dict(self) -> dict[str, int]:
        """JSON-able counters: accepted and each rejection reason."""
        return {"accepted": self.accepted, **{r.value: self.counters[r] for r in RejectReason}}
