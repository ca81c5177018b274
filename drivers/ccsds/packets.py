"""CCSDS Space Packets with ECSS PUS-C secondary headers, built and parsed with ``spacepackets``.

Addressing: every module has one APID, :func:`module_apid` (module 1, 2, 3 → APID 1, 2,
3). A telecommand's APID is its destination; a telemetry packet's APID is its source.
The CCSDS sequence count (14 bit, wraps at 16384) is kept per APID and direction.

Telecommand (all big-endian)::

    primary header      6 B   version 0, type TC, sec-header flag 1, APID, unsegmented,
                              seq count, data length
    PUS-C TC header     5 B   PUS version 2 | ack flags, service, subtype, source id (u16)
    security header    10 B   SPI (u16, = destination module), sequence number (u64)
    service payload     n B
    MAC                16 B   HMAC-SHA256 truncated to TAG_LEN, over everything above
    packet CRC          2 B   CRC-16/CCITT-FALSE (PUS packet error control)

The security header and MAC follow CCSDS SDLS (355.0-B) in spirit: authentication only,
no encryption. A *plain* telecommand (no security header or MAC) is used only inside a
service-11 schedule, which the outer authenticated packet covers.

Telemetry::

    primary header      6 B   type TM, APID = source module
    PUS-C TM header    14 B   PUS version 2 | time ref, service, subtype, message
                              counter (u16), destination id (u16), CDS short time (7 B)
    source data         n B
    packet CRC          2 B
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import crcmod.predefined
from spacepackets.ccsds.spacepacket import (
    PacketType,
    SequenceFlags,
    SpacePacketHeader,
)
from spacepackets.ecss.tc import InvalidTcCrc16Error, PusTc
from spacepackets.ecss.tm import PusTm, PusTmSecondaryHeader

from drivers.ccsds.errors import DecodeError, DecodeReason
from drivers.ccsds.timecode import TIMECODE_LEN, cds_fields, decode_time, encode_time

PRIMARY_HEADER_LEN = 6
TC_SEC_HEADER_LEN = 5
TM_SEC_HEADER_LEN = 7 + TIMECODE_LEN
SECURITY_HEADER_LEN = 10
TAG_LEN = 16  #: bytes of HMAC-SHA256 kept (128 bit), as SDLS's baseline MAC length
CRC_LEN = 2
SEQ_COUNT_MODULO = 1 << 14
MAX_APID = 2046  #: 2047 is the idle APID
GROUND_ID = 0  #: PUS source id of the ground station; TM destination id


def module_apid(module: int) -> int:
    """APID of module ``module`` (1-based)."""
    if isinstance(module, bool) or not isinstance(module, int) or not 1 <= module <= MAX_APID:
        raise ValueError(f"module={module!r} is not a module number 1..{MAX_APID}")
    return module


@dataclass(frozen=True, slots=True)
class TcPacket:
    """A parsed telecommand. ``signed`` is the bytes the MAC covers (empty if plain)."""

    apid: int
    seq_count: int
    service: int
    subtype: int
    source_id: int
    ack_flags: int
    spi: int | None
    sequence_number: int | None
    payload: bytes
    mac: bytes
    signed: bytes
    raw: bytes


@dataclass(frozen=True, slots=True)
class TmPacket:
    """A parsed telemetry packet; ``t_s`` from its CDS time code."""

    apid: int
    seq_count: int
    service: int
    subtype: int
    message_counter: int
    dest_id: int
    t_s: float
    source_data: bytes
    raw: bytes


def _check_u(name: str, value: int, bits: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < (1 << bits):
        raise ValueError(f"{name}={value!r} is not an unsigned {bits}-bit integer")


def _pus_tc(
    apid: int,
    seq_count: int,
    service: int,
    subtype: int,
    app_data: bytes,
    source_id: int,
    ack_flags: int,
) -> bytes:
    _check_u("apid", apid, 11)
    _check_u("seq_count", seq_count, 14)
    _check_u("service", service, 8)
    _check_u("subtype", subtype, 8)
    _check_u("source_id", source_id, 16)
    _check_u("ack_flags", ack_flags, 4)
    tc = PusTc(
        service=service,
        message_subtype=subtype,
        apid=apid,
        seq_count=seq_count,
        app_data=bytes(app_data),
        source_id=source_id,
        ack_flags=ack_flags,
    )
    raw = bytes(tc.pack())
    if len(raw) > 65542:
        raise ValueError(f"telecommand of {len(raw)} B exceeds the CCSDS packet limit")
    return raw


def build_plain_tc(
    apid: int,
    seq_count: int,
    service: int,
    subtype: int,
    payload: bytes = b"",
    source_id: int = GROUND_ID,
    ack_flags: int = 0b1111,
) -> bytes:
    """An unauthenticated PUS TC (only for embedding in a service-11 schedule)."""
    return _pus_tc(apid, seq_count, service, subtype, payload, source_id, ack_flags)


def build_tc(
    apid: int,
    seq_count: int,
    service: int,
    subtype: int,
    payload: bytes,
    *,
    key: bytes,
    spi: int,
    sequence_number: int,
    source_id: int = GROUND_ID,
    ack_flags: int = 0b1111,
    tag_len: int = TAG_LEN,
) -> bytes:
    """An authenticated PUS TC (layout in the module docstring)."""
    from drivers.ccsds.auth import compute_tag

    _check_u("spi", spi, 16)
    _check_u("sequence_number", sequence_number, 64)
    sec = struct.pack("!HQ", spi, sequence_number)
    placeholder = bytes(sec) + bytes(payload) + bytes(tag_len)
    draft = _pus_tc(apid, seq_count, service, subtype, placeholder, source_id, ack_flags)
    signed = draft[: -(tag_len + CRC_LEN)]
    tag = compute_tag(key, signed, tag_len)
    return _pus_tc(
        apid, seq_count, service, subtype, sec + bytes(payload) + tag, source_id, ack_flags
    )


def _parse_primary(raw: bytes, expect: PacketType) -> SpacePacketHeader:
    try:
        header = SpacePacketHeader.unpack(raw)
    except ValueError as error:
        raise DecodeError(DecodeReason.TRUNCATED, str(error)) from None
    if header.ccsds_version != 0:
        raise DecodeError(DecodeReason.BAD_HEADER, f"packet version {header.ccsds_version} != 0")
    if header.packet_type != expect:
        raise DecodeError(DecodeReason.BAD_HEADER, f"packet type {header.packet_type.name}")
    if not header.sec_header_flag:
        raise DecodeError(DecodeReason.BAD_HEADER, "secondary header flag is 0")
    if header.seq_flags != SequenceFlags.UNSEGMENTED:
        raise DecodeError(DecodeReason.BAD_HEADER, f"sequence flags {header.seq_flags.name}")
    if header.apid > MAX_APID:
        raise DecodeError(DecodeReason.BAD_HEADER, f"APID {header.apid} is idle/out of range")
    total = header.packet_len
    if len(raw) < total:
        raise DecodeError(DecodeReason.TRUNCATED, f"{len(raw)} B < packet length {total}")
    if len(raw) > total:
        raise DecodeError(DecodeReason.TRAILING_BYTES, f"{len(raw)} B > packet length {total}")
    return header


def parse_tc(raw: bytes, *, authenticated: bool = True, tag_len: int = TAG_LEN) -> TcPacket:
    """Parse one telecommand; :class:`DecodeError` for anything malformed.

    ``authenticated`` packets must hold a security header and a ``tag_len`` MAC; the MAC
    is *not* checked here (that is :class:`~drivers.ccsds.auth.TelecommandAcceptor`'s job).
    """
    raw = bytes(raw)
    header = _parse_primary(raw, PacketType.TC)
    minimum = PRIMARY_HEADER_LEN + TC_SEC_HEADER_LEN + CRC_LEN
    if authenticated:
        minimum += SECURITY_HEADER_LEN + tag_len
    if len(raw) < minimum:
        raise DecodeError(DecodeReason.TRUNCATED, f"{len(raw)} B < minimum TC {minimum} B")
    try:
        tc = PusTc.unpack(raw)
    except InvalidTcCrc16Error:
        raise DecodeError(DecodeReason.BAD_PACKET_CRC, "PUS TC CRC-16 mismatch") from None
    except ValueError as error:
        raise DecodeError(DecodeReason.BAD_SECONDARY_HEADER, str(error)) from None
    sec = tc.pus_tc_sec_header
    app = bytes(tc.app_data)
    if not authenticated:
        return TcPacket(
            header.apid,
            header.seq_count,
            sec.service,
            sec.message_subtype,
            sec.source_id,
            sec.ack_flags,
            None,
            None,
            app,
            b"",
            b"",
            raw,
        )
    spi, seq = struct.unpack_from("!HQ", app, 0)
    payload = app[SECURITY_HEADER_LEN : len(app) - tag_len]
    mac = app[len(app) - tag_len :]
    signed = raw[: len(raw) - CRC_LEN - tag_len]
    return TcPacket(
        header.apid,
        header.seq_count,
        sec.service,
        sec.message_subtype,
        sec.source_id,
        sec.ack_flags,
        spi,
        seq,
        payload,
        mac,
        signed,
        raw,
    )


#: PUS packet error control: CRC-16/CCITT-FALSE (what spacepackets computes with
#: ``fastcrc.crc16.ibm_3740``; crcmod's predefined ``"crc-ccitt-false"`` is the same CRC)
PACKET_CRC16 = crcmod.predefined.mkPredefinedCrcFun("crc-ccitt-false")
_TM_HEAD_LEN = PRIMARY_HEADER_LEN + TM_SEC_HEADER_LEN
#: (apid, service, subtype, dest_id) -> the 20 header bytes spacepackets builds for them
#: with sequence count, message counter and time 0 (the constant fields, built once)
_TM_TEMPLATES: dict[tuple[int, int, int, int], bytes] = {}
_SEQ_LEN = struct.Struct("!HH")  # packet sequence control, packet data length (bytes 2..5)
_U16 = struct.Struct("!H")  # message counter (bytes 9..10)
_DAY_MS = struct.Struct("!HI")  # CDS day and ms of day (bytes 14..19, after the P-field)


def _tm_library(
    apid: int,
    seq_count: int,
    service: int,
    subtype: int,
    timestamp: bytes,
    source_data: bytes,
    message_counter: int,
    dest_id: int,
) -> bytes:
    """The packet as spacepackets builds it (``PusTm.pack``)."""
    tm = PusTm(
        service=service,
        message_subtype=subtype,
        timestamp=timestamp,
        source_data=source_data,
        apid=apid,
        seq_count=seq_count,
        message_counter=message_counter,
        destination_id=dest_id,
    )
    return bytes(tm.pack())


def _tm_template(apid: int, service: int, subtype: int, dest_id: int) -> bytes:
    key = (apid, service, subtype, dest_id)
    head = _TM_TEMPLATES.get(key)
    if head is None:
        raw = _tm_library(apid, 0, service, subtype, encode_time(0.0), b"", 0, dest_id)
        head = _TM_TEMPLATES[key] = raw[:_TM_HEAD_LEN]
    return head


def build_tm(
    apid: int,
    seq_count: int,
    service: int,
    subtype: int,
    t_s: float,
    source_data: bytes = b"",
    *,
    message_counter: int = 0,
    dest_id: int = GROUND_ID,
) -> bytes:
    """One PUS-C telemetry packet, time-stamped ``t_s`` (s since the mission epoch).

    The header is spacepackets' own (``PusTm.pack``), built once per (APID, service,
    subtype, destination) with the varying fields zero; per packet only the sequence
    count, data length, message counter and CDS day/ms are written into a copy, and the
    CRC appended: the same bytes ``PusTm(...).pack()`` gives (hypothesis test
    ``tests/drivers/ccsds/test_tm_template.py``), without building its header objects.
    """
    _check_u("apid", apid, 11)
    _check_u("seq_count", seq_count, 14)
    _check_u("service", service, 8)
    _check_u("subtype", subtype, 8)
    _check_u("message_counter", message_counter, 16)
    _check_u("dest_id", dest_id, 16)
    data = bytes(source_data)
    data_len = TM_SEC_HEADER_LEN + len(data) + CRC_LEN - 1
    if data_len > 0xFFFF:  # too long for the length field: the library reports it
        raw = _tm_library(apid, seq_count, service, subtype, encode_time(t_s), data,
                          message_counter, dest_id)  # fmt: skip
    else:
        days, ms = cds_fields(t_s)
        head = bytearray(_tm_template(apid, service, subtype, dest_id))
        _SEQ_LEN.pack_into(head, 2, head[2] << 8 | seq_count, data_len)
        _U16.pack_into(head, 9, message_counter)
        _DAY_MS.pack_into(head, PRIMARY_HEADER_LEN + 8, days, ms)
        head += data
        head += _U16.pack(PACKET_CRC16(head))
        raw = bytes(head)
    if len(raw) > 65542:
        raise ValueError(f"telemetry packet of {len(raw)} B exceeds the CCSDS packet limit")
    return raw


def parse_tm(raw: bytes) -> TmPacket:
    """Parse one telemetry packet; :class:`DecodeError` for anything malformed.

    The steps of spacepackets' ``PusTm.unpack`` (its ``SpacePacketHeader.unpack`` and
    ``PusTmSecondaryHeader.unpack``, the length checks, the CRC over the whole packet) in
    its order, without the throw-away ``PusTm.empty()`` it builds first (a time stamp and
    its date arithmetic each time) and without unpacking the primary header twice: the
    same fields and the same errors (hypothesis test against ``PusTm.unpack``:
    ``tests/drivers/ccsds/test_tm_template.py``)."""
    raw = bytes(raw)
    header = _parse_primary(raw, PacketType.TM)  # total length == len(raw) checked there
    minimum = PRIMARY_HEADER_LEN + TM_SEC_HEADER_LEN + CRC_LEN
    if len(raw) < minimum:
        raise DecodeError(DecodeReason.TRUNCATED, f"{len(raw)} B < minimum TM {minimum} B")
    try:
        sec = PusTmSecondaryHeader.unpack(raw[PRIMARY_HEADER_LEN:], timestamp_len=TIMECODE_LEN)
    except ValueError as error:
        raise DecodeError(DecodeReason.BAD_SECONDARY_HEADER, str(error)) from None
    total = header.packet_len
    start = PRIMARY_HEADER_LEN + sec.header_size
    if total < start:  # (as PusTm.unpack; the minimum above already excludes it)
        raise DecodeError(DecodeReason.BAD_SECONDARY_HEADER, "passed packet too short")
    if PACKET_CRC16(raw[:total]) != 0:
        raise DecodeError(DecodeReason.BAD_PACKET_CRC, "PUS TM CRC-16 mismatch")
    t_s = decode_time(bytes(sec.timestamp))
    return TmPacket(
        header.apid,
        header.seq_count,
        sec.service,
        sec.message_subtype,
        sec.message_counter,
        sec.dest_id,
        t_s,
        raw[start : total - CRC_LEN],
        raw,
    )


#: offset of the source data (after the primary and the PUS-C TM secondary header)
TM_SOURCE_DATA_OFFSET = PRIMARY_HEADER_LEN + TM_SEC_HEADER_LEN


def peek_tm(raw: bytes) -> tuple[int, int, int] | None:
    """``(apid, service, subtype)`` read straight from the header bytes of what claims to
    be a PUS-C telemetry packet (type bit 0, secondary header flag 1), or ``None`` when it
    is too short or does not claim that. Nothing is validated (no CRC, no length): use it
    only to *drop* packets early; a packet that is kept must still go through
    :func:`parse_tm`, which reads the same fields from the same bytes (CCSDS 133.0-B-2
    §4.1.3: APID = the low 11 bits of bytes 0-1; ECSS-E-ST-70-41C §7.4.3.1: service and
    subtype = bytes 1 and 2 of the TM secondary header)."""
    if len(raw) < TM_SOURCE_DATA_OFFSET or raw[0] & 0x18 != 0x08:
        return None
    return ((raw[0] & 0x07) << 8) | raw[1], raw[7], raw[8]


def request_id(tc_raw_or_packet: TcPacket | bytes) -> bytes:
    """The PUS request id of a TC: its first 4 primary-header bytes (packet id + seq ctrl)."""
    raw = tc_raw_or_packet.raw if isinstance(tc_raw_or_packet, TcPacket) else tc_raw_or_packet
    if len(raw) < 4:
        raise ValueError("a request id needs the 4 first header bytes")
    return bytes(raw[:4])
