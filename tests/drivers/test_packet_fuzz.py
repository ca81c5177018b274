"""The packet and file decoders fuzzed with >= 100,000 inputs each of their own kind: PUS
TM (``parse_tm`` + ``decode_tm_payload``), authenticated PUS TC (``parse_tc`` +
``decode_tc_payload``), CAN frames of both DBCs (``CanCodec.decode``), CFDP PDUs
(``PduReader.parse_pdu``) and map files (``decode_map_file``).

Inputs: valid items (a pool of each, random contents) mutated by 1–3 bit flips, a
truncation, an extension, two items run together, or replaced by random bytes. Counted:
0 crashes (only the decoder's documented error, or ``None``), and 0 wrong accepts — every
mutation that the item's check must catch (bit flips under its CRC, any change of length)
is refused. Random bytes are only required not to crash (a CRC passes 1 in 2^n of them)."""

from __future__ import annotations

import random
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from drivers.can.codec import CanCodec, default_codec
from drivers.ccsds import pus
from drivers.ccsds.errors import DecodeError
from drivers.ccsds.packets import build_tc, module_apid, parse_tc, parse_tm
from drivers.ccsds.source import TelemetrySource
from drivers.cfdp_link import PduReader
from drivers.errors import CanDecodeError
from drivers.payload_devices import payload_codec
from hal.map_file import MapFile, MapFileError, decode_map_file, encode_map_file
from hal.transport import CanFrame

N_INPUTS = 100_000
POOL = 64
KEY = bytes(range(1, 33))


def _tm_pool(rng: random.Random) -> list[bytes]:
    src = TelemetrySource(2)
    out = []
    for i in range(POOL):
        samples = [(j + 1, "f64", rng.uniform(-1e3, 1e3)) for j in range(rng.randint(1, 6))]
        out.append(src.housekeeping(float(i), samples, rng.randrange(0xC0, 0x100)))
    return out


def _decode_tm(raw: bytes) -> Any:
    return pus.decode_tm_payload(parse_tm(raw))


def _tc_pool(rng: random.Random) -> list[bytes]:
    out = []
    for i in range(POOL):
        payload = bytes(rng.randrange(256) for _ in range(rng.randint(4, 40)))
        out.append(build_tc(module_apid(2), i, 8, 1, payload, key=KEY, spi=1,
                            sequence_number=i + 1))  # fmt: skip
    return out


def _decode_tc(raw: bytes) -> Any:
    tc = parse_tc(raw)
    try:
        return tc, pus.decode_tc_payload(tc.service, tc.subtype, tc.payload)
    except DecodeError:
        return tc, None  # the packet is sound; its payload is not one of ours


def _codecs() -> list[CanCodec]:
    return [default_codec(), payload_codec()]


def _can_pool(rng: random.Random) -> list[tuple[CanCodec, CanFrame]]:
    out = []
    for codec in _codecs():
        for name in codec.message_codecs:
            for _ in range(4):
                out.append((codec, codec.encode(name, rng.randrange(1, 4), {}, strict=False)))
    return out


def _cfdp_pool(tmp: Path) -> list[bytes]:
    """The PDUs of one clean map transfer (the transfer test's recording)."""
    from tests.drivers.test_cfdp_map_transfer import _recorded_pdus

    return _recorded_pdus(tmp)[:-1]  # (its last item is the file itself)


def _map_pool(rng: random.Random) -> list[bytes]:
    out = []
    for i in range(8):
        n = rng.randint(0, 40)
        g = np.random.default_rng(i)
        bins = np.zeros((4, 8), dtype=bool)
        m = MapFile(2, 0.02, float(i), g.normal(size=(n, 3)), g.integers(1, 9, n), bins)
        out.append(encode_map_file(m))
    return out


def _mutate(rng: random.Random, item: bytes, other: bytes) -> tuple[bytes, bool]:
    """(input, must be refused): flips, truncation, extension, concatenation, or junk."""
    b = bytearray(item)
    kind = rng.randrange(5)
    if kind == 0:
        for i in rng.sample(range(8 * len(b)), rng.randint(1, 3)):
            b[i // 8] ^= 0x80 >> (i % 8)
    elif kind == 1:
        del b[rng.randrange(0, len(b)) :]
    elif kind == 2:
        b += bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
    elif kind == 3:
        b += other
    else:
        return bytes(rng.randrange(256) for _ in range(rng.randint(0, 2 * len(item)))), False
    return bytes(b), True


def _fuzz(items: list[bytes], decode: Callable[[bytes], Any], errors: tuple[type, ...],
          seed: str) -> dict[str, int]:  # fmt: skip
    rng = random.Random(seed)
    counts = {"inputs": 0, "crashes": 0, "wrong_accepts": 0, "refused": 0}
    while counts["inputs"] < N_INPUTS:
        item, other = rng.choice(items), rng.choice(items)
        raw, must_refuse = _mutate(rng, item, other)
        counts["inputs"] += 1
        try:
            out = decode(raw)
        except errors:
            counts["refused"] += 1
            continue
        except Exception:
            counts["crashes"] += 1
            continue
        if out is None:
            counts["refused"] += 1
        elif must_refuse and raw != item:
            counts["wrong_accepts"] += 1
    return counts


def _check(counts: dict[str, int]) -> None:
    assert counts["inputs"] >= N_INPUTS
    assert counts["crashes"] == 0 and counts["wrong_accepts"] == 0, counts
    assert counts["refused"] > N_INPUTS // 2, counts  # the mutations did reach the checks


@pytest.mark.slow
def test_tm_packets_fuzz_100k() -> None:
    _check(_fuzz(_tm_pool(random.Random(1)), _decode_tm, (DecodeError,), "tm"))


@pytest.mark.slow
def test_tc_packets_fuzz_100k() -> None:
    _check(_fuzz(_tc_pool(random.Random(2)), _decode_tc, (DecodeError,), "tc"))


@pytest.mark.slow
def test_map_files_fuzz_100k() -> None:
    _check(_fuzz(_map_pool(random.Random(3)), decode_map_file, (MapFileError,), "map"))


@pytest.mark.slow
def test_cfdp_pdus_fuzz_100k(tmp_path: Path) -> None:
    reader = PduReader(2, downlink=True)
    _check(_fuzz(_cfdp_pool(tmp_path), reader.parse_pdu, (), "cfdp"))


def _crc8_may_miss(sent: bytes, got: bytes) -> bool:
    """Whether the E2E CRC-8 (x^8 + x^2 + x + 1 = (x + 1) · a degree-7 primitive) may
    pass this corruption: it catches every odd number of flipped bits and two flips
    within 127 bits of each other, so an even number of flips in a frame longer than
    15 bytes (the 32-byte CAN FD telemetry) can pass. The bus's own CRC-17/21 is what
    protects those frames on the wire."""
    if len(sent) != len(got) or len(sent) <= 15:
        return False
    flips = sum(bin(a ^ b).count("1") for a, b in zip(sent, got, strict=True))
    return flips % 2 == 0


@pytest.mark.slow
def test_can_frames_fuzz_100k() -> None:
    """Frames of every message of both DBCs, the data mutated (the identifier kept, or
    replaced by a random 11-bit one for the junk inputs). Refused: every change of length
    and every flip the CRC-8 is sure to see (``_crc8_may_miss``)."""
    pool = _can_pool(random.Random(4))
    rng = random.Random("can")
    counts = {"inputs": 0, "crashes": 0, "wrong_accepts": 0, "refused": 0}
    while counts["inputs"] < N_INPUTS:
        codec, frame = rng.choice(pool)
        data, must_refuse = _mutate(rng, bytes(frame.data), bytes(rng.choice(pool)[1].data))
        aid = frame.arbitration_id if must_refuse else rng.randrange(0x800)
        if must_refuse and _crc8_may_miss(bytes(frame.data), data):
            must_refuse = False
        counts["inputs"] += 1
        try:
            codec.decode(CanFrame(aid, data[:64]))
        except CanDecodeError:
            counts["refused"] += 1
            continue
        except Exception:
            counts["crashes"] += 1
            continue
        if must_refuse and data[:64] != bytes(frame.data):
            counts["wrong_accepts"] += 1
    _check(counts)
