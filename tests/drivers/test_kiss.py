"""KISS framing with the length-checked CRC-32C (SMACK flag)."""

from __future__ import annotations

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from drivers import kiss
from drivers.errors import KissError

SETTINGS = settings(max_examples=80, derandomize=True, deadline=None)
datas = st.binary(min_size=0, max_size=300)


def test_escaping_follows_the_kiss_spec() -> None:
    """FEND → FESC TFEND and FESC → FESC TFESC (KISS, Chepponis & Karn 1987)."""
    frame = kiss.encode(b"\xc0\xdb", crc=False)
    assert frame == bytes([0xC0, 0x00, 0xDB, 0xDC, 0xDB, 0xDD, 0xC0])


def test_crc_frame_layout_is_flag_length_data_crc32c() -> None:
    """Command bit 7 set, LEN (2 B big-endian), data, CRC-32C (check 0xE3069283) over
    command + LEN + data, big-endian."""
    assert kiss.CRC32C(b"123456789") == 0xE3069283
    frame = kiss.encode(b"hi", crc=True)
    raw = kiss.unescape(frame[1:-1])
    assert raw[:3] == b"\x80\x00\x02" and raw[3:5] == b"hi"
    assert raw[-4:] == kiss.CRC32C(raw[:-4]).to_bytes(4, "big")


def test_bad_command_or_port_is_rejected() -> None:
    """Command outside 0..15 or port outside 0..7 (SMACK) names the value."""
    with pytest.raises(KissError, match="command 16"):
        kiss.encode(b"", command=16)
    with pytest.raises(KissError, match="port 8"):
        kiss.encode(b"", port=8, crc=True)


@SETTINGS
@given(st.lists(st.tuples(datas, st.integers(0, 6), st.integers(0, 7)), min_size=1, max_size=4),
       st.booleans())  # fmt: skip
def test_roundtrip(frames: list[tuple[bytes, int, int]], crc: bool) -> None:
    """Frames encode and decode to the same (command, port, data)."""
    stream = b"".join(kiss.encode(d, c, p, crc) for d, c, p in frames)
    out = kiss.KissDecoder(require_crc=crc).feed(stream)
    assert [(f.data, f.command, f.port) for f in out] == frames


@SETTINGS
@given(st.binary(max_size=500), datas)
def test_garbage_never_raises_and_recovers(garbage: bytes, good: bytes) -> None:
    """Random bytes then a good SMACK frame: nothing raises, nothing unsent comes out (garbage
    holding a frame with a valid CRC-16 is excluded), the good frame decodes."""
    pieces = garbage.split(bytes([kiss.FEND]))
    assume(not any(_valid(p) for p in pieces[1:-1]))
    dec = kiss.KissDecoder(require_crc=True)
    out = dec.feed(garbage) + dec.feed(kiss.encode(good, crc=True))
    assert [f.data for f in out] == [good]


@SETTINGS
@given(datas, datas, st.data())
def test_corrupted_frame_is_dropped(first: bytes, second: bytes, data: st.DataObject) -> None:
    """A bit flip or truncation in a SMACK frame drops it (counted); the next decodes."""
    frame = kiss.encode(first, crc=True)
    if data.draw(st.booleans()):
        bad = frame[: data.draw(st.integers(1, len(frame) - 1))]
    else:
        bit = data.draw(st.integers(8, 8 * (len(frame) - 1) - 1))
        buf = bytearray(frame)
        buf[bit // 8] ^= 1 << (bit % 8)
        bad = bytes(buf)
    dec = kiss.KissDecoder(require_crc=True)
    out = dec.feed(bad) + dec.feed(kiss.encode(second, crc=True))
    assert out and out[-1].data == second
    assert all(f.data in (first, second) for f in out)


@SETTINGS
@given(st.binary(max_size=300))
def test_decode_body_raises_only_kiss_error(body: bytes) -> None:
    """decode_body on arbitrary bytes raises KissError or returns the frame that encodes
    back to exactly those bytes (nothing is made up)."""
    try:
        f = kiss.decode_body(body, require_crc=True)
    except KissError:
        return
    if f.command == kiss.RETURN:
        assert kiss.unescape(body)[0] == kiss.RETURN
    else:
        assert kiss.encode(f.data, f.command, f.port, crc=True)[1:-1] == body


def _valid(body: bytes) -> bool:
    try:
        kiss.decode_body(body, require_crc=True)
    except KissError:
        return False
    return bool(body)


def _unescape_bytewise(data: bytes) -> bytes | None:
    """Reference: the KISS rule applied byte by byte (None where it is an error)."""
    out = bytearray()
    it = iter(data)
    for b in it:
        if b == kiss.FESC:
            nxt = next(it, None)
            if nxt == kiss.TFEND:
                out.append(kiss.FEND)
            elif nxt == kiss.TFESC:
                out.append(kiss.FESC)
            else:
                return None
        elif b == kiss.FEND:
            return None
        else:
            out.append(b)
    return bytes(out)


@settings(max_examples=300, derandomize=True, deadline=None)
@given(st.lists(st.sampled_from([0x00, 0x41, kiss.FEND, kiss.FESC, kiss.TFEND, kiss.TFESC])))
def test_unescape_matches_the_bytewise_rule(values: list[int]) -> None:
    """``unescape`` (split-based, no per-byte loop) accepts exactly what the byte-by-byte
    KISS rule accepts and gives the same bytes (reference: the rule of the module
    docstring, applied one byte at a time)."""
    data = bytes(values)
    ref = _unescape_bytewise(data)
    if ref is None:
        with pytest.raises(KissError):
            kiss.unescape(data)
    else:
        assert kiss.unescape(data) == ref
