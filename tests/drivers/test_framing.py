"""COBS + length + CRC-32C framing and its stream decoder."""

from __future__ import annotations

import pytest
from cobs import cobs
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from drivers.errors import CrcError, FrameError, ProtocolError
from drivers.framing import CRC32C, MAX_PAYLOAD, StreamDecoder, decode_frame, encode_frame

payloads = st.binary(min_size=1, max_size=300)
SETTINGS = settings(max_examples=80, derandomize=True, deadline=None)


def _is_valid_frame(body: bytes) -> bool:
    try:
        decode_frame(body)
    except ProtocolError:
        return False
    return True


def test_crc_is_crc32c_check_value() -> None:
    """CRC-32C (Castagnoli) check value for b"123456789" is 0xE3069283 (CRC catalogue)."""
    assert CRC32C(b"123456789") == 0xE3069283


def test_frame_layout_matches_cobs_reference() -> None:
    """A frame is 0x00 + COBS(len16 + payload + CRC-32C(len16 + payload), big-endian) +
    0x00 (cobs package as reference)."""
    payload = b"\x00\x11\x00"
    head = b"\x00\x03" + payload
    frame = encode_frame(payload)
    assert frame == b"\x00" + cobs.encode(head + CRC32C(head).to_bytes(4, "big")) + b"\x00"
    assert frame.count(0) == 2
    assert decode_frame(encode_frame(b"")[1:-1]) == b""


def test_bad_payload_length_is_rejected() -> None:
    """Oversize payloads are refused with the length named."""
    with pytest.raises(FrameError, match=str(MAX_PAYLOAD + 1)):
        encode_frame(bytes(MAX_PAYLOAD + 1))


def test_single_bit_flip_is_a_crc_or_frame_error() -> None:
    """Every single-bit flip of a frame body is detected (CRC-32C detects all 1-bit errors)."""
    body = encode_frame(b"attitude")[1:-1]
    for bit in range(8 * len(body)):
        bad = bytearray(body)
        bad[bit // 8] ^= 1 << (bit % 8)
        pieces = bytes(bad).split(b"\x00")
        assert not any(_is_valid_frame(p) for p in pieces if p)


@SETTINGS
@given(st.lists(payloads, min_size=1, max_size=5), st.data())
def test_roundtrip_with_arbitrary_read_boundaries(sent: list[bytes], data: st.DataObject) -> None:
    """Frames split across reads at arbitrary points decode to exactly what was sent."""
    stream = b"".join(encode_frame(p) for p in sent)
    cuts = sorted(data.draw(st.lists(st.integers(0, len(stream)), max_size=8)))
    dec = StreamDecoder()
    out: list[bytes] = []
    prev = 0
    for c in [*cuts, len(stream)]:
        out += dec.feed(stream[prev:c])
        prev = c
    assert out == sent
    assert dec.stats.dropped == 0


@SETTINGS
@given(st.binary(max_size=600), st.lists(payloads, min_size=1, max_size=3))
def test_garbage_never_raises_and_stream_recovers(garbage: bytes, sent: list[bytes]) -> None:
    """Random bytes before good frames: no exception, no payload that was not sent, and every
    good frame after the garbage decodes. (Garbage that itself happens to hold a frame with a
    valid CRC-32C and length — odds 2^-32 per candidate — is excluded: a CRC cannot reject it.)"""
    assume(not any(_is_valid_frame(c) for c in garbage.split(b"\x00")[:-1] if c))
    dec = StreamDecoder()
    out = dec.feed(garbage) + dec.feed(b"".join(encode_frame(p) for p in sent))
    assert out == sent


@SETTINGS
@given(payloads, payloads, st.data())
def test_truncated_and_corrupted_frames(first: bytes, second: bytes, data: st.DataObject) -> None:
    """A truncated or bit-flipped frame is dropped and counted; the next frame decodes."""
    frame = encode_frame(first)
    if data.draw(st.booleans()):
        bad = frame[: data.draw(st.integers(0, len(frame) - 2))]  # truncated (lost tail)
    else:
        bit = data.draw(st.integers(8, 8 * (len(frame) - 1) - 1))
        buf = bytearray(frame)
        buf[bit // 8] ^= 1 << (bit % 8)
        bad = bytes(buf)
    dec = StreamDecoder()
    out = dec.feed(bad) + dec.feed(encode_frame(second))
    assert out[-1] == second
    assert all(p in (first, second) for p in out)
    if first not in out and len(bad) > 1:
        assert dec.stats.dropped >= 1


@SETTINGS
@given(st.binary(max_size=400))
def test_decode_frame_raises_only_protocol_errors(body: bytes) -> None:
    """decode_frame on arbitrary bytes returns a payload with a matching CRC or raises
    FrameError / CrcError — nothing else."""
    try:
        payload = decode_frame(body)
    except (FrameError, CrcError):
        return
    assert encode_frame(payload)[1:-1] == body


def test_oversize_run_is_discarded_until_next_delimiter() -> None:
    """A run longer than any legal frame is dropped (bounded memory), then decoding resumes."""
    dec = StreamDecoder(max_payload=64)
    assert dec.feed(b"\x01" * 500) == []
    assert dec.stats.oversize == 1
    assert dec.feed(b"\x01" * 10 + encode_frame(b"ok")) == [b"ok"]
    assert dec.stats.garbage_bytes >= 510
