"""Beacon packets: the radio's repeated ASCII beacon as a CCSDS space packet of its own APID.

The radio repeats its beacon payload on its own (``hal.devices.UhfRadio.set_beacon``),
on the same downlink as the PUS telemetry. So that a space-packet decoder never meets
bare text between packets, the beacon goes out as a space packet (CCSDS 133.0-B-2):

========================  ====  =============================================
primary header            6 B   version 0, type TM, no secondary header, APID
                                :func:`beacon_apid` (``BEACON_APID_BASE`` +
                                module), unsegmented, count 0 (the radio
                                repeats the same bytes), data length
text length               1 B   u8, 1..:data:`MAX_TEXT`
text                      n B   printable ASCII, e.g. ``BOLAS m1 DISPOSAL inflated=1``
========================  ====  =============================================

No PUS secondary header and no packet CRC: the text is the whole message and the KISS
SMACK CRC of the link frame protects it. The XTCE (``ground.xtce``) describes it.
"""

from __future__ import annotations

from dataclasses import dataclass

from spacepackets.ccsds.spacepacket import (
    PacketType,
    SequenceFlags,
    SpacePacketHeader,
)

from drivers.ccsds.errors import DecodeError, DecodeReason
from drivers.ccsds.packets import PRIMARY_HEADER_LEN

#: beacon APID of module m = BEACON_APID_BASE + m (module APIDs are 1..MAX_BEACON_MODULE)
BEACON_APID_BASE = 0x400
MAX_BEACON_MODULE = 0x3FE
MAX_TEXT = 255


def beacon_apid(module: int) -> int:
    """APID of module ``module``'s beacon packets."""
    if isinstance(module, bool) or not isinstance(module, int):
        raise ValueError(f"module={module!r} is not a module number")
    if not 1 <= module <= MAX_BEACON_MODULE:
        raise ValueError(f"module={module} has no beacon APID (1..{MAX_BEACON_MODULE})")
    return BEACON_APID_BASE + module


def is_beacon_apid(apid: int) -> bool:
    return BEACON_APID_BASE < apid <= BEACON_APID_BASE + MAX_BEACON_MODULE


@dataclass(frozen=True, slots=True)
class Beacon:
    module: int
    text: str


def _check_text(text: bytes) -> None:
    if not 1 <= len(text) <= MAX_TEXT:
        raise ValueError(f"beacon text of {len(text)} B: expected 1..{MAX_TEXT}")
    if any(not 0x20 <= b < 0x7F for b in text):
        raise ValueError(f"beacon text {text!r} is not printable ASCII")


def build_beacon(module: int, text: bytes) -> bytes:
    """The beacon packet of ``module`` carrying ``text`` (printable ASCII)."""
    text = bytes(text)
    _check_text(text)
    data = bytes((len(text),)) + text
    header = SpacePacketHeader(
        packet_type=PacketType.TM,
        apid=beacon_apid(module),
        seq_count=0,
        data_len=len(data) - 1,
        sec_header_flag=False,
        seq_flags=SequenceFlags.UNSEGMENTED,
    )
    return header.pack() + data


def peek_beacon(raw: bytes) -> bool:
    """Whether ``raw`` claims to be a beacon (TM, no secondary header, a beacon APID)."""
    if len(raw) < PRIMARY_HEADER_LEN:
        return False
    first = (raw[0] << 8) | raw[1]
    return first >> 11 == 0 and is_beacon_apid(first & 0x7FF)


def parse_beacon(raw: bytes) -> Beacon:
    """Decode a beacon packet; :class:`DecodeError` for anything else."""
    raw = bytes(raw)
    if not peek_beacon(raw):
        raise DecodeError(DecodeReason.BAD_HEADER, "not a beacon packet header")
    if (raw[2] >> 6) != SequenceFlags.UNSEGMENTED:
        raise DecodeError(DecodeReason.BAD_HEADER, "beacon packet is segmented")
    data_len = ((raw[4] << 8) | raw[5]) + 1
    data = raw[PRIMARY_HEADER_LEN:]
    if len(data) != data_len:
        reason = DecodeReason.TRUNCATED if len(data) < data_len else DecodeReason.TRAILING_BYTES
        raise DecodeError(reason, f"beacon data of {len(data)} B, header says {data_len}")
    if data_len < 2 or data[0] != data_len - 1:
        raise DecodeError(
            DecodeReason.BAD_PAYLOAD, f"beacon text length {data[0]} != {data_len - 1}"
        )
    try:
        _check_text(data[1:])
    except ValueError as error:
        raise DecodeError(DecodeReason.BAD_VALUE, str(error)) from None
    apid = ((raw[0] << 8) | raw[1]) & 0x7FF
    return Beacon(apid - BEACON_APID_BASE, data[1:].decode("ascii"))
