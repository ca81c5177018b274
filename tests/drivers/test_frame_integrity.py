"""Frames that cannot be stretched: exhaustive corruption of COBS and KISS frames.

For every payload length 0..255 (random content, seeded, rich in delimiter and escape
bytes): every single-bit flip of the whole frame (delimiters included), every deletion of
the last or first byte (and of a few inner ones), every insertion of one non-delimiter
byte at the end (and at a few inner positions), and every corruption of the closing
delimiter (followed by the next good frame) — none decodes to anything but the good
frame that follows it.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Iterator

import pytest

from drivers import framing, kiss
from drivers.ccsds.framing import KissDeframer

LENGTHS = range(256)
NEXT = b"next-good-frame"


def _payload(rng: random.Random, n: int) -> bytes:
    pool = [0x00, 0xC0, 0xDB, 0xDC, 0xDD, 0x01, 0xFF]
    return bytes(rng.choice(pool) if rng.random() < 0.3 else rng.randrange(256) for _ in range(n))


def _variants(frame: bytes, delimiter: int, rng: random.Random) -> Iterator[bytes]:
    """Every single-bit flip, one-byte deletion and (non-delimiter) one-byte extension."""
    for bit in range(8 * len(frame)):
        bad = bytearray(frame)
        bad[bit // 8] ^= 1 << (bit % 8)
        yield bytes(bad)
    yield frame[:-2] + frame[-1:]  # lost its last byte
    yield frame[:1] + frame[2:]  # lost its first byte
    for _ in range(4):  # lost an inner byte
        i = rng.randrange(1, len(frame) - 1)
        yield frame[:i] + frame[i + 1 :]
    for value in range(256):  # gain one byte at the end of the body
        if value != delimiter:
            yield frame[:-1] + bytes([value]) + frame[-1:]
    for _ in range(4):  # and at a few inner positions
        i = rng.randrange(1, len(frame))
        value = rng.choice([v for v in range(256) if v != delimiter])
        yield frame[:i] + bytes([value]) + frame[i:]


class _Codec:
    def __init__(
        self,
        name: str,
        delimiter: int,
        encode: Callable[[bytes], bytes],
        decoder: Callable[[], Callable[[bytes], list[bytes]]],
    ) -> None:
        self.name, self.delimiter, self.encode, self.decoder = name, delimiter, encode, decoder


def _cobs_decoder() -> Callable[[bytes], list[bytes]]:
    return framing.StreamDecoder().feed


def _kiss_decoder() -> Callable[[bytes], list[bytes]]:
    dec = kiss.KissDecoder(require_crc=True)
    return lambda data: [f.data for f in dec.feed(data)]


def _ccsds_decoder() -> Callable[[bytes], list[bytes]]:
    dec = KissDeframer()
    return lambda data: [p for p in dec.feed(data) if isinstance(p, bytes)]


CODECS = [
    _Codec("cobs", 0x00, framing.encode_frame, _cobs_decoder),
    _Codec("kiss", kiss.FEND, lambda p: kiss.encode(p, crc=True), _kiss_decoder),
]


@pytest.mark.slow
@pytest.mark.parametrize("codec", CODECS, ids=lambda c: c.name)
def test_no_corrupted_frame_of_0_to_255_bytes_is_accepted(codec: _Codec) -> None:
    rng = random.Random(16)
    trials = 0
    for n in LENGTHS:
        payload = _payload(rng, n)
        frame = codec.encode(payload)
        assert codec.decoder()(frame) == [payload]
        for bad in _variants(frame, codec.delimiter, rng):
            out = codec.decoder()(bad)
            assert out == [], (n, bad.hex(), out)
            trials += 1
        # closing delimiter corrupted into every other value, the next frame behind it
        good_next = codec.encode(NEXT)
        for value in range(256):
            if value != codec.delimiter:
                feed = codec.decoder()
                assert feed(frame[:-1] + bytes([value]) + good_next) == [NEXT], (n, value)
                trials += 1
    assert trials > 400_000


@pytest.mark.parametrize("codec", CODECS, ids=lambda c: c.name)
def test_a_lossy_copy_of_a_frame_never_decodes_inside_a_stream(codec: _Codec) -> None:
    """The same corruptions inside a running stream (a decoder that has seen frames):
    each bad frame costs only itself, the frame after it always arrives."""
    rng = random.Random(7)
    feed = codec.decoder()
    good_next = codec.encode(NEXT)
    for n in (0, 1, 2, 5, 64, 253, 254, 255):
        frame = codec.encode(_payload(rng, n))
        for bad in _variants(frame, codec.delimiter, rng):
            assert feed(bad + good_next) == [NEXT], (n, bad.hex())


def test_the_ccsds_deframer_rejects_the_same_corruptions() -> None:
    """The packet layer's deframer (ground station, SITL) shares the decoder rules."""
    rng = random.Random(3)
    for n in (1, 17, 200):
        frame = kiss.encode(_payload(rng, n), crc=True)
        for bad in _variants(frame, kiss.FEND, rng):
            assert _ccsds_decoder()(bad) == []


def test_require_crc_refuses_every_frame_without_it() -> None:
    """Plain data frames and Return (0xFF: bit 7 set, no CRC) are dropped on a CRC link."""
    dec = kiss.KissDecoder(require_crc=True)
    plain = kiss.encode(b"hello", crc=False)
    ret = bytes([kiss.FEND, kiss.RETURN]) + b"hello" + bytes([kiss.FEND])
    assert dec.feed(plain + ret) == []
    assert dec.stats.errors == 2
    assert kiss.KissDecoder(require_crc=False).feed(ret)[0].command == kiss.RETURN


def test_max_frame_is_enforced_on_both_ends() -> None:
    """encode refuses a frame above MAX_FRAME; the decoder drops one (built by hand)."""
    too_long = bytes(kiss.MAX_FRAME)
    with pytest.raises(kiss.KissError, match="MAX_FRAME"):
        kiss.encode(too_long, crc=True)
    head = bytes([0x80]) + len(too_long).to_bytes(2, "big") + too_long
    raw = head + kiss.CRC32C(head).to_bytes(4, "big")
    frame = bytes([kiss.FEND]) + kiss.escape(raw) + bytes([kiss.FEND])
    dec = kiss.KissDecoder(require_crc=True)
    assert dec.feed(frame) == []
    assert dec.stats.errors == 1
    biggest = bytes(kiss.MAX_FRAME - 1 - kiss.CRC_OVERHEAD)
    assert dec.feed(kiss.encode(biggest, crc=True))[0].data == biggest


@pytest.mark.parametrize("junk_len", [4095, 4096, 4097, 5000, 20_000])
@pytest.mark.parametrize("chunk", [1, 7, 4096, 10**6])
def test_a_long_junk_run_never_costs_the_next_good_frame(junk_len: int, chunk: int) -> None:
    """Junk without FEND (longer than any frame), then a FEND and good frames: every good
    frame arrives however the stream is cut into reads; memory stays bounded."""
    rng = random.Random(junk_len)
    junk = bytes(rng.choice([b for b in range(256) if b != kiss.FEND]) for _ in range(junk_len))
    good = [kiss.encode(b"one", crc=True), kiss.encode(b"two", crc=True)]
    for prefix in (b"", bytes([kiss.FEND])):  # junk inside a frame, or before any FEND
        stream = prefix + junk + b"".join(good)
        dec = kiss.KissDecoder(require_crc=True)
        ccsds = KissDeframer()
        out: list[bytes] = []
        packets: list[bytes] = []
        for i in range(0, len(stream), chunk):
            out += [f.data for f in dec.feed(stream[i : i + chunk])]
            packets += [p for p in ccsds.feed(stream[i : i + chunk]) if isinstance(p, bytes)]
            assert len(dec._split._buf) <= kiss.MAX_BODY
        assert out == [b"one", b"two"]
        assert packets == [b"one", b"two"]


@pytest.mark.parametrize("junk_len", [5000, 20_000])
def test_cobs_long_junk_run_never_costs_the_next_good_frame(junk_len: int) -> None:
    junk = bytes(range(1, 256)) * (junk_len // 255 + 1)
    for chunk in (1, 13, 10**6):
        dec = framing.StreamDecoder()
        stream = junk + framing.encode_frame(b"one") + framing.encode_frame(b"two")
        out: list[bytes] = []
        for i in range(0, len(stream), chunk):
            out += dec.feed(stream[i : i + chunk])
        assert out == [b"one", b"two"]
