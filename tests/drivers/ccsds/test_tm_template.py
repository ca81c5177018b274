"""``build_tm``'s header template gives the bytes spacepackets builds, for any packet;
``parse_tm`` gives what a parse through ``PusTm.unpack`` gives, for any bytes.

Reference: the independent library itself: ``spacepackets.ecss.tm.PusTm(...).pack()``
with a ``CdsShortTimestamp`` (spacepackets 0.32) is the expected output, byte for byte;
``build_tm`` only reuses a header spacepackets built once per (APID, service, subtype,
destination) and writes the varying fields into a copy. Bad input is refused as before.
For parsing, the reference is the previous ``parse_tm`` (``PusTm.unpack`` whole, kept
below): the same packet fields, or the same ``DecodeError`` reason and detail.
"""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from spacepackets.ccsds.spacepacket import PacketType
from spacepackets.ccsds.time import CdsShortTimestamp
from spacepackets.ecss.tm import InvalidTmCrc16Error, PusTm

from drivers.ccsds.errors import DecodeError, DecodeReason
from drivers.ccsds.packets import (
    CRC_LEN,
    PRIMARY_HEADER_LEN,
    TM_SEC_HEADER_LEN,
    TmPacket,
    _parse_primary,
    build_tm,
    parse_tm,
)
from drivers.ccsds.timecode import EPOCH_DAYS, MAX_T_S, MS_PER_DAY, TIMECODE_LEN, decode_time


def _library(apid, seq, service, subtype, t_s, data, counter, dest):
    days, ms = divmod(round(t_s * 1000.0), MS_PER_DAY)
    stamp = CdsShortTimestamp(EPOCH_DAYS + days, ms, init_dt_unix_stamp=False).pack()
    return bytes(
        PusTm(
            service=service,
            message_subtype=subtype,
            timestamp=stamp,
            source_data=data,
            apid=apid,
            seq_count=seq,
            message_counter=counter,
            destination_id=dest,
        ).pack()
    )


@settings(max_examples=300, deadline=None)
@given(
    apid=st.integers(0, 2047),
    seq=st.integers(0, 2**14 - 1),
    service=st.integers(0, 255),
    subtype=st.integers(0, 255),
    t_s=st.one_of(st.floats(0.0, MAX_T_S), st.floats(0.0, 1e5), st.sampled_from([0.0, MAX_T_S])),
    data=st.binary(max_size=300),
    counter=st.integers(0, 2**16 - 1),
    dest=st.integers(0, 2**16 - 1),
)
def test_build_tm_equals_spacepackets(apid, seq, service, subtype, t_s, data, counter, dest):
    """Same bytes as ``PusTm.pack`` (twice: the second call uses the cached template)."""
    expected = _library(apid, seq, service, subtype, t_s, data, counter, dest)
    for _ in range(2):
        got = build_tm(apid, seq, service, subtype, t_s, data, message_counter=counter,
                       dest_id=dest)  # fmt: skip
        assert got == expected
    if apid <= 2046:
        tm = parse_tm(got)  # and it parses back through spacepackets (CRC included)
        assert (tm.apid, tm.seq_count, tm.service, tm.subtype) == (apid, seq, service, subtype)
        assert (tm.message_counter, tm.dest_id, tm.source_data) == (counter, dest, data)


def test_build_tm_large_packet_through_library():
    """A source field too long for the 16-bit length goes to the library, which refuses."""
    with pytest.raises((ValueError, OverflowError)):
        build_tm(1, 0, 3, 25, 1.0, bytes(70000))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"apid": 2048}, "apid"),
        ({"seq_count": -1}, "seq_count"),
        ({"service": 256}, "service"),
        ({"t_s": -1.0}, "t_s"),
        ({"t_s": float("nan")}, "t_s"),
    ],
)
def test_build_tm_refuses_bad_fields(kwargs, field):
    """Out-of-range fields raise ValueError naming the field (nothing cached is used)."""
    args = {"apid": 1, "seq_count": 0, "service": 3, "subtype": 25, "t_s": 1.0, **kwargs}
    with pytest.raises(ValueError, match=field):
        build_tm(**args)


def _parse_tm_library(raw: bytes) -> TmPacket:
    """``parse_tm`` as it was: the whole packet through ``PusTm.unpack``."""
    raw = bytes(raw)
    header = _parse_primary(raw, PacketType.TM)
    minimum = PRIMARY_HEADER_LEN + TM_SEC_HEADER_LEN + CRC_LEN
    if len(raw) < minimum:
        raise DecodeError(DecodeReason.TRUNCATED, f"{len(raw)} B < minimum TM {minimum} B")
    try:
        tm = PusTm.unpack(raw, timestamp_len=TIMECODE_LEN)
    except InvalidTmCrc16Error:
        raise DecodeError(DecodeReason.BAD_PACKET_CRC, "PUS TM CRC-16 mismatch") from None
    except ValueError as error:
        raise DecodeError(DecodeReason.BAD_SECONDARY_HEADER, str(error)) from None
    sec = tm.pus_tm_sec_header
    t_s = decode_time(bytes(sec.timestamp))
    return TmPacket(header.apid, header.seq_count, sec.service, sec.message_subtype,
                    sec.message_counter, sec.dest_id, t_s, bytes(tm.source_data), raw)  # fmt: skip


def _outcome(fn, raw):
    try:
        return fn(raw)
    except DecodeError as error:
        return (error.reason, error.detail)


@st.composite
def tm_bytes(draw):
    """Real packets, bit-flipped, truncated, extended, retyped, or random bytes."""
    kind = draw(st.sampled_from(["real", "flip", "cut", "extend", "byte", "random"]))
    if kind == "random":
        return draw(st.binary(max_size=80))
    raw = bytearray(build_tm(draw(st.integers(0, 2047)), draw(st.integers(0, 2**14 - 1)),
                             draw(st.integers(0, 255)), draw(st.integers(0, 255)),
                             draw(st.floats(0.0, 1e6)), draw(st.binary(max_size=60)),
                             message_counter=draw(st.integers(0, 2**16 - 1))))  # fmt: skip
    if kind == "flip":
        bit = draw(st.integers(0, 8 * len(raw) - 1))
        raw[bit // 8] ^= 0x80 >> (bit % 8)
    elif kind == "cut":
        raw = raw[: draw(st.integers(0, len(raw) - 1))]
    elif kind == "extend":
        raw += draw(st.binary(min_size=1, max_size=4))
    elif kind == "byte":
        raw[draw(st.integers(0, len(raw) - 1))] = draw(st.integers(0, 255))
    return bytes(raw)


@settings(max_examples=500, deadline=None)
@given(tm_bytes())
def test_parse_tm_equals_the_pustm_unpack_parse(raw):
    """Same packet or same error (reason and detail) as the whole-``PusTm.unpack`` parse."""
    assert _outcome(parse_tm, raw) == _outcome(_parse_tm_library, raw)


def test_parse_tm_reports_a_bad_crc_and_a_bad_pus_version():
    """A flipped CRC bit and a PUS version 1 header: the library's reasons and texts."""
    raw = bytearray(build_tm(1, 3, 3, 25, 2.5, b"abc"))
    raw[-1] ^= 1
    assert _outcome(parse_tm, bytes(raw)) == (DecodeReason.BAD_PACKET_CRC,
                                              "PUS TM CRC-16 mismatch")  # fmt: skip
    raw = bytearray(build_tm(1, 3, 3, 25, 2.5, b"abc"))
    raw[6] = 0x10
    reason, detail = _outcome(parse_tm, bytes(raw))
    assert reason is DecodeReason.BAD_SECONDARY_HEADER and "PUS version" in detail
    assert _outcome(_parse_tm_library, bytes(raw)) == (reason, detail)
