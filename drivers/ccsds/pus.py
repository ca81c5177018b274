"""PUS services this mission speaks, and their payloads.

=========  =======  ==========================================================
service    subtype  meaning (payload)
=========  =======  ==========================================================
1 verif.   1/2      TM acceptance success / failure
           3/4      TM start of execution success / failure
           7/8      TM completion success / failure
                    payload: request id (4 B: TC packet id + seq ctrl),
                    security sequence number (u64), and for failures a failure
                    code (u16) + typed values (see :mod:`drivers.ccsds.values`)
3 HK       25       TM housekeeping report: structure id (SID, u16), then
                    for a *declared* structure (SID < TAGGED_SID_MIN) a validity
                    mask (u64, bit i: parameter i has been written) and the
                    structure's parameters in their declared order and types,
                    without type codes; for a *tagged* structure (SID >=
                    TAGGED_SID_MIN: crosslink, map parts) per sample the
                    channel id (u16) + typed value
5 events   1..4     TM event report, severity info/low/medium/high: event id
                    (u16) + the event's parameters in their declared order and
                    types, without type codes
8 funct.   1        TC perform function: opcode (u32) + typed argument values
           200      TC arm a critical function (mission-specific): opcode (u32)
                    + SHA-256 of the argument bytes, first 8 B
11 sched.  1/2/3    TC enable / disable / reset the time-based schedule (empty)
           4        TC insert activities: count (u8), then per activity a CDS
                    release time (7 B), length (u16) and a plain PUS TC
17 test    1/2      TC ping / TM ping reply (empty)
=========  =======  ==========================================================
"""

from __future__ import annotations

import enum
import hashlib
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from drivers.ccsds.errors import DecodeError, DecodeReason
from drivers.ccsds.packets import TcPacket, TmPacket, parse_tc
from drivers.ccsds.timecode import TIMECODE_LEN, decode_time, encode_time
from drivers.ccsds.values import (
    decode_plain_values,
    decode_value,
    decode_values,
    encode_plain,
    encode_value,
    encode_values,
)

Values = list[tuple[str, Any]]


class Service(enum.IntEnum):
    VERIFICATION = 1
    HOUSEKEEPING = 3
    EVENT = 5
    FUNCTION = 8
    SCHEDULE = 11
    TEST = 17


class Verification(enum.IntEnum):
    ACCEPTANCE_SUCCESS = 1
    ACCEPTANCE_FAILURE = 2
    START_SUCCESS = 3
    START_FAILURE = 4
    COMPLETION_SUCCESS = 7
    COMPLETION_FAILURE = 8


class Severity(enum.IntEnum):
    """Event severity = service-5 subtype."""

    INFO = 1
    LOW = 2
    MEDIUM = 3
    HIGH = 4


HK_REPORT = 25
#: structure ids from here on carry id-tagged, self-describing samples
TAGGED_SID_MIN = 0xC0
#: most parameters of one declared structure (bits of its validity mask)
MAX_STRUCTURE_PARAMS = 64
PERFORM_FUNCTION = 1
ARM_FUNCTION = 200
SCHEDULE_ENABLE, SCHEDULE_DISABLE, SCHEDULE_RESET, SCHEDULE_INSERT = 1, 2, 3, 4
PING, PING_REPLY = 1, 2
ARGS_DIGEST_LEN = 8

#: (service, subtype) a telecommand may carry
TC_KINDS = {
    (8, PERFORM_FUNCTION),
    (8, ARM_FUNCTION),
    (11, SCHEDULE_ENABLE),
    (11, SCHEDULE_DISABLE),
    (11, SCHEDULE_RESET),
    (11, SCHEDULE_INSERT),
    (17, PING),
}
_FAILURES = {
    Verification.ACCEPTANCE_FAILURE,
    Verification.START_FAILURE,
    Verification.COMPLETION_FAILURE,
}


# ---------------------------------------------------------------- decoded payloads
@dataclass(frozen=True, slots=True)
class FunctionCall:
    opcode: int
    args: Values
    args_bytes: bytes


@dataclass(frozen=True, slots=True)
class ArmRequest:
    opcode: int
    args_digest: bytes


@dataclass(frozen=True, slots=True)
class ScheduleControl:
    subtype: int


@dataclass(frozen=True, slots=True)
class ScheduledActivity:
    release_t_s: float
    tc: TcPacket


@dataclass(frozen=True, slots=True)
class ScheduleInsert:
    activities: list[ScheduledActivity]


@dataclass(frozen=True, slots=True)
class Ping:
    pass


@dataclass(frozen=True, slots=True)
class VerificationReport:
    kind: Verification
    request_id: bytes
    sequence_number: int
    failure_code: int | None
    failure_data: Values


@dataclass(frozen=True, slots=True)
class HousekeepingReport:
    structure_id: int
    samples: list[tuple[int, str, Any]]  #: (channel id, type name, value)


@dataclass(frozen=True, slots=True)
class StructureReport:
    """TM[3,25] of a declared structure: decode ``body`` with :func:`decode_structure`
    and the structure's declared types."""

    structure_id: int
    valid_mask: int
    body: bytes


@dataclass(frozen=True, slots=True)
class EventReport:
    """TM[5,x]: decode ``body`` with :func:`decode_event_args` and the event's types."""

    severity: Severity
    event_id: int
    body: bytes


@dataclass(frozen=True, slots=True)
class PingReply:
    pass


TcPayload = FunctionCall | ArmRequest | ScheduleControl | ScheduleInsert | Ping
TmPayload = VerificationReport | HousekeepingReport | StructureReport | EventReport | PingReply


# ---------------------------------------------------------------- encoders
def args_digest(args_bytes: bytes) -> bytes:
    """First 8 B of SHA-256 of the encoded arguments (binds an arm to one execute)."""
    return hashlib.sha256(bytes(args_bytes)).digest()[:ARGS_DIGEST_LEN]


def encode_function(opcode: int, args: Sequence[tuple[str, Any]] = ()) -> bytes:
    if isinstance(opcode, bool) or not isinstance(opcode, int) or not 0 <= opcode < 2**32:
        raise ValueError(f"opcode={opcode!r} is not a u32")
    return struct.pack("!I", opcode) + encode_values(args)


def encode_arm(opcode: int, args: Sequence[tuple[str, Any]] = ()) -> bytes:
    if isinstance(opcode, bool) or not isinstance(opcode, int) or not 0 <= opcode < 2**32:
        raise ValueError(f"opcode={opcode!r} is not a u32")
    return struct.pack("!I", opcode) + args_digest(encode_values(args))


def encode_schedule_insert(activities: Sequence[tuple[float, bytes]]) -> bytes:
    """``activities``: (release t_s, plain PUS TC bytes) pairs, at most 255."""
    if len(activities) > 255:
        raise ValueError(f"{len(activities)} activities > 255 per insert")
    out = bytearray((len(activities),))
    for t_s, tc in activities:
        if len(tc) > 0xFFFF:
            raise ValueError("embedded TC longer than 65535 B")
        out += encode_time(t_s) + struct.pack("!H", len(tc)) + bytes(tc)
    return bytes(out)


def encode_verification(
    kind: Verification,
    request_id: bytes,
    sequence_number: int,
    failure_code: int | None = None,
    failure_data: Sequence[tuple[str, Any]] = (),
) -> bytes:
    kind = Verification(kind)
    if len(request_id) != 4:
        raise ValueError(f"request_id of {len(request_id)} B, expected 4")
    out = bytes(request_id) + struct.pack("!Q", sequence_number)
    if kind in _FAILURES:
        if failure_code is None or not 0 <= failure_code < 2**16:
            raise ValueError(f"failure_code={failure_code!r} must be a u16 for {kind.name}")
        out += struct.pack("!H", failure_code) + encode_values(failure_data)
    elif failure_code is not None:
        raise ValueError(f"{kind.name} carries no failure code")
    return out


def encode_housekeeping(structure_id: int, samples: Sequence[tuple[int, str, Any]]) -> bytes:
    """A tagged structure: (channel id, wire type, value) samples."""
    if not TAGGED_SID_MIN <= structure_id < 2**16:
        raise ValueError(
            f"structure_id={structure_id} is not a tagged SID (>= 0x{TAGGED_SID_MIN:x})"
        )
    out = bytearray(struct.pack("!H", structure_id))
    for channel_id, type_name, value in samples:
        if not 0 <= channel_id < 2**16:
            raise ValueError(f"channel id {channel_id} is not a u16")
        out += struct.pack("!H", channel_id) + encode_value(type_name, value)
    return bytes(out)


def encode_structure(
    structure_id: int, valid_mask: int, values: Sequence[tuple[str, Any]]
) -> bytes:
    """A declared structure: SID, validity mask, then ``values`` ((declared type, value),
    in the structure's order) without type codes."""
    if not 0 <= structure_id < TAGGED_SID_MIN:
        raise ValueError(
            f"structure_id={structure_id} is not a declared SID (< 0x{TAGGED_SID_MIN:x})"
        )
    if len(values) > MAX_STRUCTURE_PARAMS:
        raise ValueError(f"{len(values)} parameters > {MAX_STRUCTURE_PARAMS} per structure")
    if not 0 <= valid_mask < 2 ** len(values) or (not values and valid_mask):
        raise ValueError(f"valid_mask=0x{valid_mask:x} has bits beyond {len(values)} parameters")
    head = struct.pack("!HQ", structure_id, valid_mask)
    return head + b"".join(encode_plain(t, v) for t, v in values)


def decode_structure(report: StructureReport, types: Sequence[str]) -> list[Any]:
    """The parameter values of a declared structure, in order (``types`` from the
    dictionary). :class:`DecodeError` if the body does not hold exactly those types."""
    if report.valid_mask >> len(types):
        raise DecodeError(
            DecodeReason.BAD_PAYLOAD,
            f"SID {report.structure_id}: mask 0x{report.valid_mask:x} beyond "
            f"{len(types)} parameters",
        )
    return decode_plain_values(report.body, types)


def encode_event(event_id: int, args: Sequence[tuple[str, Any]] = ()) -> bytes:
    """Event id, then ``args`` ((declared type, value), in the event's order) without type
    codes."""
    if not 0 <= event_id < 2**16:
        raise ValueError(f"event_id={event_id} is not a u16")
    return struct.pack("!H", event_id) + b"".join(encode_plain(t, v) for t, v in args)


def decode_event_args(report: EventReport, types: Sequence[str]) -> list[Any]:
    """The parameters of an event report, in order (``types`` from the dictionary)."""
    return decode_plain_values(report.body, types)


# ---------------------------------------------------------------- decoders
def _need(data: bytes, n: int, what: str) -> None:
    if len(data) < n:
        raise DecodeError(DecodeReason.TRUNCATED, f"{what}: {len(data)} B < {n} B")


def decode_tc_payload(service: int, subtype: int, payload: bytes) -> TcPayload:
    """The service payload of an accepted TC; :class:`DecodeError` if it does not parse."""
    if (service, subtype) not in TC_KINDS:
        raise DecodeError(DecodeReason.UNKNOWN_SERVICE, f"TC[{service},{subtype}]")
    if service == Service.FUNCTION and subtype == PERFORM_FUNCTION:
        _need(payload, 4, "TC[8,1]")
        (opcode,) = struct.unpack_from("!I", payload)
        return FunctionCall(opcode, decode_values(payload, 4), bytes(payload[4:]))
    if service == Service.FUNCTION:
        if len(payload) != 4 + ARGS_DIGEST_LEN:
            raise DecodeError(DecodeReason.BAD_PAYLOAD, f"TC[8,200] of {len(payload)} B != 12")
        (opcode,) = struct.unpack_from("!I", payload)
        return ArmRequest(opcode, bytes(payload[4:]))
    if service == Service.TEST:
        if payload:
            raise DecodeError(DecodeReason.BAD_PAYLOAD, "TC[17,1] carries no data")
        return Ping()
    if subtype != SCHEDULE_INSERT:
        if payload:
            raise DecodeError(DecodeReason.BAD_PAYLOAD, f"TC[11,{subtype}] carries no data")
        return ScheduleControl(subtype)
    _need(payload, 1, "TC[11,4]")
    count = payload[0]
    pos = 1
    activities = []
    for i in range(count):
        _need(payload[pos:], TIMECODE_LEN + 2, f"TC[11,4] activity {i}")
        t_s = decode_time(payload[pos : pos + TIMECODE_LEN])
        (length,) = struct.unpack_from("!H", payload, pos + TIMECODE_LEN)
        pos += TIMECODE_LEN + 2
        _need(payload[pos:], length, f"TC[11,4] activity {i} body")
        inner = parse_tc(payload[pos : pos + length], authenticated=False)
        pos += length
        activities.append(ScheduledActivity(t_s, inner))
    if pos != len(payload):
        raise DecodeError(DecodeReason.TRAILING_BYTES, f"TC[11,4]: {len(payload) - pos} B extra")
    return ScheduleInsert(activities)


_VERIFICATION_SUBTYPES = frozenset(int(v) for v in Verification)
_SEVERITY_SUBTYPES = frozenset(int(v) for v in Severity)
_U16 = struct.Struct("!H")


def decode_tm_payload(tm: TmPacket) -> TmPayload:
    """The service payload of a telemetry packet; :class:`DecodeError` if it does not parse."""
    data, service, subtype = tm.source_data, tm.service, tm.subtype
    if service == Service.VERIFICATION and subtype in _VERIFICATION_SUBTYPES:
        kind = Verification(subtype)
        _need(data, 12, f"TM[1,{subtype}]")
        req, (seq,) = bytes(data[:4]), struct.unpack_from("!Q", data, 4)
        if kind in _FAILURES:
            _need(data, 14, f"TM[1,{subtype}] failure code")
            (code,) = struct.unpack_from("!H", data, 12)
            return VerificationReport(kind, req, seq, code, decode_values(data, 14))
        if len(data) != 12:
            raise DecodeError(DecodeReason.TRAILING_BYTES, f"TM[1,{subtype}] of {len(data)} B")
        return VerificationReport(kind, req, seq, None, [])
    if service == Service.HOUSEKEEPING and subtype == HK_REPORT:
        _need(data, 2, "TM[3,25]")
        (structure,) = _U16.unpack_from(data)
        if structure < TAGGED_SID_MIN:
            _need(data, 10, "TM[3,25] validity mask")
            (mask,) = struct.unpack_from("!Q", data, 2)
            return StructureReport(structure, mask, bytes(data[10:]))
        pos, samples, end = 2, [], len(data)
        while pos < end:
            if end - pos < 2:  # (what _need(data[pos:], 2, …) says, without the copy)
                raise DecodeError(
                    DecodeReason.TRUNCATED, f"TM[3,25] channel id: {end - pos} B < 2 B"
                )
            (channel,) = _U16.unpack_from(data, pos)
            name, value, pos = decode_value(data, pos + 2)
            samples.append((channel, name, value))
        return HousekeepingReport(structure, samples)
    if service == Service.EVENT and subtype in _SEVERITY_SUBTYPES:
        _need(data, 2, f"TM[5,{subtype}]")
        (event_id,) = struct.unpack_from("!H", data)
        return EventReport(Severity(subtype), event_id, bytes(data[2:]))
    if service == Service.TEST and subtype == PING_REPLY:
        if data:
            raise DecodeError(DecodeReason.BAD_PAYLOAD, "TM[17,2] carries no data")
        return PingReply()
    raise DecodeError(DecodeReason.UNKNOWN_SERVICE, f"TM[{service},{subtype}]")
