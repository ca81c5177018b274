"""Each stream decoder fuzzed with >= 100,000 inputs of its own kind: random bytes, bit
flips, truncations, extensions, concatenations of good and bad frames, and random read
splits. Counted per decoder: 0 crashes (any exception fails), 0 wrong accepts (every
payload out is one that was sent), 0 good frames lost after junk (each round ends with a
good frame behind a delimiter, and it must arrive)."""

from __future__ import annotations

import random
from collections.abc import Callable

import pytest

from drivers import framing, kiss
from drivers.ccsds.framing import KissDeframer

N_INPUTS = 100_000


def _mutate(rng: random.Random, frame: bytes) -> bytes:
    kind = rng.randrange(5)
    b = bytearray(frame)
    if kind == 0 and b:  # bit flips (1..3)
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(b))
            b[i] ^= 1 << rng.randrange(8)
    elif kind == 1 and len(b) > 1:  # truncation
        del b[rng.randrange(1, len(b)) :]
    elif kind == 2:  # extension
        b += bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
    elif kind == 3:  # random bytes instead
        b = bytearray(rng.randbytes(rng.randint(0, 64)))
    else:  # an inner byte changed to a delimiter-ish value
        if b:
            b[rng.randrange(len(b))] = rng.choice([0x00, 0xC0, 0xDB, 0xDC, 0xDD])
    return bytes(b)


Codec = tuple[Callable[[bytes], bytes], Callable[[], Callable[[bytes], list[bytes]]]]


def _kiss_feed() -> Callable[[bytes], list[bytes]]:
    dec = kiss.KissDecoder(require_crc=True)
    return lambda d: [f.data for f in dec.feed(d)]


def _ccsds_feed() -> Callable[[bytes], list[bytes]]:
    dec = KissDeframer()
    return lambda d: [p for p in dec.feed(d) if isinstance(p, bytes)]


CODECS: dict[str, Codec] = {
    "cobs": (framing.encode_frame, lambda: framing.StreamDecoder().feed),
    "kiss": (lambda p: kiss.encode(p, crc=True), _kiss_feed),
    "ccsds-kiss": (lambda p: kiss.encode(p, crc=True), _ccsds_feed),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(CODECS))
def test_decoder_fuzz_100k(name: str) -> None:
    encode, make = CODECS[name]
    rng = random.Random(name)
    feed = make()
    inputs = good_lost = wrong = 0
    while inputs < N_INPUTS:
        sent = [rng.randbytes(rng.randint(0, 80)) for _ in range(3)]
        frames = [encode(p) for p in sent]
        stream = b"".join(_mutate(rng, f) if rng.random() < 0.7 else f for f in frames)
        inputs += len(frames)
        marker = b"MARK" + rng.randbytes(4)
        stream += encode(marker)
        out: list[bytes] = []
        i = 0
        while i < len(stream):  # random read boundaries
            j = i + rng.randint(1, 40)
            out += feed(stream[i:j])
            i = j
        wrong += sum(1 for p in out if p not in sent and p != marker)
        good_lost += marker not in out
    assert wrong == 0 and good_lost == 0
