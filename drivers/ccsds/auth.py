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
* **Persistence** (``store``, :mod:`drivers.ccsds.link_state`): the window's highest
  number and the key epoch are written durably *before* a command is handed out as
  :class:`Accepted`, so no restart or power loss re-opens the window; a boot restores them
  with every number up to the highest marked seen. A boot that finds no valid record is
  *locked*: it refuses every command (RESYNC_REQUIRED) except the resynchronisation
  command (``resync_opcode``) carrying this boot's random nonce, which the module reports
  in an event; that command sets the window to its own sequence number. An arm never
  survives a boot.
* **Keys**: weak keys are refused (:func:`check_key_strength`); the critical re-key
  command (``rekey_opcode``) carries the new key wrapped under the current one
  (:func:`wrap_key`); accepting it switches keys, starts the new key's window empty and
  increments the key epoch, durably. Sequence numbers from :data:`SEQUENCE_WARN_AT` on
  raise a notice (re-key long before 2^64 - 1).

Every rejection is a :class:`Rejected` with a :class:`RejectReason`, counted in
:attr:`TelecommandAcceptor.counters`; a rejected command has no effect on anything (the
acceptor's state changes only as written above). The acceptor is pure: no I/O, no
import of the flight software; the flight side turns a rejection into an event.
"""

from __future__ import annotations

import enum
import hashlib
import hmac
import secrets
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

from drivers.ccsds.errors import DecodeError, DecodeReason
from drivers.ccsds.link_state import LinkState, LinkStateStore
from drivers.ccsds.packets import TAG_LEN, TcPacket, module_apid, parse_tc
from drivers.ccsds.pus import (
    ArmRequest,
    FunctionCall,
    ScheduleInsert,
    TcPayload,
    args_digest,
    decode_tc_payload,
)

MIN_KEY_LEN = 32
#: fewest distinct byte values a key must have (a random 32-byte key has ~26 or more)
MIN_DISTINCT_BYTES = 8
DEFAULT_WINDOW = 64
DEFAULT_ARM_WINDOW_S = 30.0
#: sequence numbers from here on raise a ``sequence_warning`` notice (half the space)
SEQUENCE_WARN_AT = 2**63
_WRAP_SALT_LEN = 16
_WRAP_CHECK_LEN = 8


def check_key_strength(key: bytes, source: str = "key") -> bytes:
    """``key`` if it is acceptable, else ValueError naming ``source`` and the weakness:
    shorter than 32 bytes, fewer than 8 distinct byte values (all-zero, repeated bytes)
    or a repetition of a pattern of 16 bytes or less."""
    key = bytes(key)
    if len(key) < MIN_KEY_LEN:
        raise ValueError(f"{source}: key of {len(key)} B is shorter than {MIN_KEY_LEN} B")
    if len(set(key)) < MIN_DISTINCT_BYTES:
        raise ValueError(
            f"{source}: key has only {len(set(key))} distinct byte values "
            f"(all-zero or repeated bytes); need >= {MIN_DISTINCT_BYTES}"
        )
    for period in range(1, 17):
        if all(key[i] == key[i % period] for i in range(len(key))):
            raise ValueError(f"{source}: key repeats a {period}-byte pattern")
    return key


def _wrap_stream(old_key: bytes, salt: bytes) -> bytes:
    return hmac.new(bytes(old_key), b"bolas-rekey" + salt, hashlib.sha256).digest()


def _wrap_check(new_key: bytes) -> bytes:
    return hmac.new(bytes(new_key), b"bolas-rekey-check", hashlib.sha256).digest()[:_WRAP_CHECK_LEN]


def wrap_key(old_key: bytes, new_key: bytes, salt: bytes | None = None) -> str:
    """The re-key command's argument (hex): a random salt, ``new_key`` XOR
    HMAC-SHA256(old_key, "bolas-rekey" || salt), and an 8-byte check HMAC(new_key, …).
    The command itself is authenticated under ``old_key``; the new key never goes in
    clear on the link."""
    new_key = check_key_strength(new_key, "new key")
    if len(new_key) != 32:
        raise ValueError(f"new key of {len(new_key)} B: the re-key command carries 32 B")
    salt = secrets.token_bytes(_WRAP_SALT_LEN) if salt is None else salt
    stream = _wrap_stream(old_key, salt)
    wrapped = bytes(a ^ b for a, b in zip(new_key, stream, strict=True))
    return (salt + wrapped + _wrap_check(new_key)).hex()


def rekey_salt(old_key: bytes, new_key: bytes) -> bytes:
    """The salt the ground wraps ``new_key`` with: HMAC-SHA256(old_key, "bolas-rekey-salt"
    || new_key), first 16 bytes. Deterministic, so the arm (whose digest covers the
    argument) and the re-key command, built by separate runs, carry the same argument;
    one per key pair, and nobody without the old key can compute it."""
    mac = hmac.new(bytes(old_key), b"bolas-rekey-salt" + bytes(new_key), hashlib.sha256)
    return mac.digest()[:_WRAP_SALT_LEN]


def unwrap_key(old_key: bytes, text: str) -> bytes:
    """Inverse of :func:`wrap_key`; ValueError if the text or the key it holds is bad."""
    try:
        raw = bytes.fromhex(text)
    except (TypeError, ValueError):
        raise ValueError("re-key argument is not hex") from None
    if len(raw) != _WRAP_SALT_LEN + 32 + _WRAP_CHECK_LEN:
        raise ValueError(f"re-key argument of {len(raw)} B, expected 56 B")
    salt, wrapped, check = raw[:16], raw[16:48], raw[48:]
    new_key = bytes(a ^ b for a, b in zip(wrapped, _wrap_stream(old_key, salt), strict=True))
    if not hmac.compare_digest(_wrap_check(new_key), check):
        raise ValueError("re-key check value does not verify (wrapped under another key?)")
    return check_key_strength(new_key, "new key")


MAX_SEQ = 2**64 - 1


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
    RESYNC_REQUIRED = "resync_required"  #: link state lost: only the resync is taken
    STATE_NOT_SAVED = "state_not_saved"  #: the anti-replay state could not be stored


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

    def __init__(self, size: int = DEFAULT_WINDOW, highest: int = -1, all_seen: bool = False):
        if not 1 <= size <= 4096:
            raise ValueError(f"window size={size} must be 1..4096")
        self.size = size
        self.highest = highest
        full = (1 << size) - 1
        self._seen = 0 if highest < 0 else full if all_seen else 1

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
            if shift >= self.size:  # a jump past the window: nothing in it was seen
                self._seen = 1
            else:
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

    ``module``: this module's number; ``key``: its provisioned HMAC key (epoch 0; a key
    of a later epoch comes from ``store``); ``critical_opcodes``: opcodes that need
    arm-then-execute; ``now_s`` in ``accept`` is the caller's clock (flight clock on
    board, simulated time in SITL). ``store``: where the anti-replay state persists (None:
    memory only, every boot starts fresh — simulations); ``resync_opcode`` /
    ``rekey_opcode``: the link commands of the module docstring. :attr:`notices` collects
    what the flight side should report as events (drained by the caller).
    """

    module: int
    key: bytes
    critical_opcodes: frozenset[int] = frozenset()
    window: int = DEFAULT_WINDOW
    arm_window_s: float = DEFAULT_ARM_WINDOW_S
    tag_len: int = TAG_LEN
    store: LinkStateStore | None = None
    resync_opcode: int | None = None
    rekey_opcode: int | None = None
    counters: Counter[RejectReason] = field(default_factory=Counter)
    accepted: int = 0
    key_epoch: int = 0
    #: (kind, details) for the flight side's events, oldest first
    notices: list[tuple[str, dict[str, Any]]] = field(default_factory=list)
    _replay: ReplayWindow = field(init=False)
    _armed: _Arm | None = field(init=False, default=None)
    _apid: int = field(init=False)
    _nonce: int | None = field(init=False, default=None)
    _warned: bool = field(init=False, default=False)

    def __post_init__(self) -> None:
        self._apid = module_apid(self.module)
        self.key = check_key_strength(self.key, f"key for module {self.module}")
        if not self.arm_window_s > 0:
            raise ValueError(f"arm_window_s={self.arm_window_s} must be > 0")
        self.critical_opcodes = frozenset(self.critical_opcodes)
        self._replay = ReplayWindow(self.window)
        if self.store is not None:
            self._restore(self.store)

    def _restore(self, store: LinkStateStore) -> None:
        state = store.load()
        if state is not None and state.key is not None:
            try:
                check_key_strength(state.key, "stored key")
            except ValueError as error:
                store.problems = [str(error)]
                state = None
        if state is None:
            self._lock(store.problems)
            return
        if state.key is not None:
            self.key = state.key
        self.key_epoch = state.key_epoch
        self._replay = ReplayWindow(self.window, state.highest, all_seen=True)
        self.notices.append(
            ("state_restored", {"key_epoch": self.key_epoch, "highest": state.highest})
        )

    def _lock(self, problems: list[str]) -> None:
        self._nonce = secrets.randbits(63)
        self.notices.append(
            (
                "resync_required",
                {"nonce": self._nonce, "key_epoch": self.key_epoch,
                 "why": "; ".join(problems)[:160]},
            )
        )  # fmt: skip

    @property
    def locked(self) -> bool:
        """True while the link waits for the resynchronisation command."""
        return self._nonce is not None

    @property
    def resync_nonce(self) -> int | None:
        """This boot's resynchronisation nonce while locked (reported in an event)."""
        return self._nonce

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
        seq = packet.sequence_number
        assert seq is not None
        if self._nonce is not None:
            return self._resync(packet, seq)
        stale = self._replay.check(seq)
        if stale is not None:
            return self._reject(
                stale,
                f"sequence {seq}, highest {self._replay.highest}, window {self._replay.size}",
                packet,
            )
        # Authentic and fresh: from here on the sequence number is used up.
        self._replay.commit(seq)
        if seq >= SEQUENCE_WARN_AT and not self._warned:
            self._warned = True
            self.notices.append(("sequence_warning", {"sequence": seq, "limit": MAX_SEQ}))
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
        if isinstance(command, FunctionCall) and command.opcode == self.rekey_opcode:
            return self._rekey(packet, command)
        state = LinkState(self.key_epoch, self._replay.highest, self._epoch_key)
        return self._persisted(packet, command, state)

    @property
    def _epoch_key(self) -> bytes | None:
        return self.key if self.key_epoch > 0 else None

    def _persisted(
        self, packet: TcPacket, command: TcPayload, state: LinkState
    ) -> Accepted | Rejected:
        """Store ``state`` durably, then hand the command out (refused if it cannot be
        stored: executing it would let a restart accept it again)."""
        if self.store is not None:
            try:
                self.store.save(state)
            except OSError as error:
                return self._reject(
                    RejectReason.STATE_NOT_SAVED, f"link state not stored: {error}", packet
                )
        self.accepted += 1
        return Accepted(packet, command)

    def _resync(self, packet: TcPacket, seq: int) -> Accepted | Rejected:
        """While locked: only the resync command with this boot's nonce is taken."""
        try:
            command = decode_tc_payload(packet.service, packet.subtype, packet.payload)
        except DecodeError:
            command = None
        nonce = None
        if isinstance(command, FunctionCall) and command.opcode == self.resync_opcode:
            nonce = command.args[0][1] if command.args else None
        if nonce != self._nonce or command is None:
            return self._reject(
                RejectReason.RESYNC_REQUIRED,
                f"link state lost: send the resync command with nonce {self._nonce}",
                packet,
            )
        result = self._persisted(packet, command, LinkState(self.key_epoch, seq, self._epoch_key))
        if isinstance(result, Accepted):
            self._nonce = None
            self._replay = ReplayWindow(self.window, seq, all_seen=True)
            self.notices.append(("resynced", {"sequence": seq, "key_epoch": self.key_epoch}))
        return result

    def _rekey(self, packet: TcPacket, command: FunctionCall) -> Accepted | Rejected:
        """The (armed, authenticated) re-key: unwrap, store, switch, new empty window."""
        text = command.args[0][1] if command.args else None
        try:
            new_key = unwrap_key(self.key, text if isinstance(text, str) else "")
        except ValueError as error:
            return self._reject(RejectReason.BAD_PAYLOAD, str(error), packet)
        if new_key == self.key:
            return self._reject(RejectReason.BAD_PAYLOAD, "new key equals the current key", packet)
        epoch = self.key_epoch + 1
        result = self._persisted(packet, command, LinkState(epoch, -1, new_key))
        if isinstance(result, Accepted):
            self.key, self.key_epoch, self._warned = new_key, epoch, False
            self._replay = ReplayWindow(self.window)
            self.notices.append(("rekeyed", {"key_epoch": epoch}))
        return result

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
