"""Declared PUS-3 structures and PUS-5 parameters: fixed types, no type codes on the wire.

The layout is checked against an independent decoder (``struct`` with the format the
declared types spell), round trips, and random / mutated bodies that must decode to the
declared types or raise :class:`DecodeError`, never anything else.
"""

from __future__ import annotations

import math
import random
import struct

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drivers.ccsds import pus
from drivers.ccsds.errors import DecodeError
from drivers.ccsds.packets import build_tm, parse_tm
from drivers.ccsds.values import decode_plain_values, encode_plain

_FIXED = {"bool": "?", "u8": "B", "u16": "H", "u32": "I", "u64": "Q", "i64": "q", "f64": "d"}


def test_structure_bytes_are_what_struct_reads_with_the_declared_types() -> None:
    """SID, u64 mask and values big-endian back to back: an independent ``struct`` unpack
    with the declared formats reads them (no type byte anywhere)."""
    values = [("u64", 7), ("f64", -2.5), ("bool", True), ("i64", -9)]
    body = pus.encode_structure(0x22, 0b1011, values)
    sid, mask, a, b, c, d = struct.unpack("!HQQd?q", body)
    assert (sid, mask, a, b, c, d) == (0x22, 0b1011, 7, -2.5, True, -9)
    assert len(body) == 2 + 8 + 8 + 8 + 1 + 8


def test_strings_carry_a_u16_length_and_events_their_values_in_order() -> None:
    body = pus.encode_event(0x2601, [("str", "héllo"), ("f64", 3.5)])
    assert body == b"\x26\x01\x00\x06" + "héllo".encode() + struct.pack("!d", 3.5)
    report = pus.decode_tm_payload(parse_tm(build_tm(1, 0, 5, 2, 0.0, body)))
    assert isinstance(report, pus.EventReport)
    assert pus.decode_event_args(report, ["str", "f64"]) == ["héllo", 3.5]


def test_wrong_declared_types_are_caught() -> None:
    """A body decoded with types other than the ones it was written with fails: too few,
    too many, or a string length running past the end."""
    body = pus.encode_structure(5, 1, [("u64", 1), ("f64", 2.0)])
    report = pus.decode_tm_payload(parse_tm(build_tm(1, 0, 3, 25, 0.0, body)))
    assert isinstance(report, pus.StructureReport)
    with pytest.raises(DecodeError):
        pus.decode_structure(report, ["u64"])  # 8 B left over
    with pytest.raises(DecodeError):
        pus.decode_structure(report, ["u64", "f64", "bool"])  # runs out
    with pytest.raises(DecodeError):
        pus.decode_structure(report, ["str", "u64"])  # length 0 then 8 B left, or overrun
    with pytest.raises(DecodeError):
        pus.decode_structure(pus.StructureReport(5, 0b100, report.body), ["u64", "f64"])


def test_encoder_refuses_tagged_sids_masks_beyond_the_values_and_bad_values() -> None:
    with pytest.raises(ValueError, match="declared SID"):
        pus.encode_structure(0xC0, 0, [])
    with pytest.raises(ValueError, match="valid_mask"):
        pus.encode_structure(3, 0b100, [("u64", 0), ("u64", 0)])
    with pytest.raises(ValueError, match="outside"):
        pus.encode_structure(3, 1, [("u64", -1)])
    with pytest.raises(ValueError, match="tagged SID"):
        pus.encode_housekeeping(3, [])


_TYPE = st.sampled_from(["bool", "u8", "u16", "u32", "u64", "i64", "f64", "str", "bytes"])


def _value(draw: st.DrawFn, wire: str) -> object:
    strategies = {
        "bool": st.booleans(),
        "u8": st.integers(0, 255),
        "u16": st.integers(0, 2**16 - 1),
        "u32": st.integers(0, 2**32 - 1),
        "u64": st.integers(0, 2**64 - 1),
        "i64": st.integers(-(2**63), 2**63 - 1),
        "f64": st.floats(allow_nan=True),
        "str": st.text(max_size=40),
        "bytes": st.binary(max_size=40),
    }
    return draw(strategies[wire])


@st.composite
def _structures(draw: st.DrawFn) -> tuple[list[str], list[object], int]:
    types = draw(st.lists(_TYPE, max_size=12))
    values = [_value(draw, t) for t in types]
    mask = draw(st.integers(0, 2 ** len(types) - 1))
    return types, values, mask


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_structures())
def test_any_structure_round_trips(case: tuple[list[str], list[object], int]) -> None:
    types, values, mask = case
    body = pus.encode_structure(7, mask, list(zip(types, values, strict=True)))
    report = pus.decode_tm_payload(parse_tm(build_tm(2, 0, 3, 25, 1.0, body)))
    assert isinstance(report, pus.StructureReport) and report.valid_mask == mask
    out = pus.decode_structure(report, types)
    for got, want in zip(out, values, strict=True):
        if isinstance(want, float) and math.isnan(want):
            assert isinstance(got, float) and math.isnan(got)
        else:
            assert got == want


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_TYPE, max_size=8), st.binary(max_size=80))
def test_random_bodies_decode_or_raise_decode_error(types: list[str], body: bytes) -> None:
    try:
        values = decode_plain_values(body, types)
    except DecodeError:
        return
    assert b"".join(encode_plain(t, v) for t, v in zip(types, values, strict=True)) == body


def test_fuzz_100k_mutated_structures() -> None:
    """100,000 bodies (random, bit flips, truncations, extensions of a good one): every
    decode gives the declared types re-encoding to the same bytes, or a DecodeError."""
    rng = random.Random(15)
    types = ["u64", "str", "f64", "bool", "i64", "str"]
    good = b"".join(
        encode_plain(t, v)
        for t, v in zip(types, [3, "mode", 1.5, True, -4, '{"a":1}'], strict=True)
    )
    accepted = 0
    for i in range(100_000):
        body = bytearray(good)
        kind = i % 4
        if kind == 0:
            body = bytearray(rng.randbytes(rng.randrange(0, 60)))
        elif kind == 1:
            pos = rng.randrange(len(body) * 8)
            body[pos // 8] ^= 1 << (pos % 8)
        elif kind == 2:
            del body[rng.randrange(len(body)) :]
        else:
            body += rng.randbytes(rng.randrange(1, 4))
        try:
            values = decode_plain_values(bytes(body), types)
        except DecodeError:
            continue
        accepted += 1
        again = b"".join(encode_plain(t, v) for t, v in zip(types, values, strict=True))
        assert again == bytes(body)
    assert accepted > 0  # bit flips inside numbers decode (to other numbers), as they must
