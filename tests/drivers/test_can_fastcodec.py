"""The compiled per-message codecs give exactly what cantools gives (the reference) on
every message of both DBC files: same bytes, same decoded values and types, same
accept/reject decisions in strict mode."""

from __future__ import annotations

import math
from pathlib import Path

import cantools
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.can.codec import CRC8, DBC_PATH, NODE_MASK, CanCodec, c_crc
from drivers.can.fastcodec import (
    CantoolsMessageCodec,
    CompiledMessageCodec,
    clip,
    raw_bounds,
    supports,
)

SETTINGS = settings(max_examples=60, derandomize=True, deadline=None)
DBCS = [DBC_PATH, Path(DBC_PATH).with_name("payload.dbc")]
MESSAGES = [m for p in DBCS for m in cantools.database.load_file(str(p)).messages]
IDS = [m.name for m in MESSAGES]


@pytest.mark.parametrize("msg", MESSAGES, ids=IDS)
def test_every_message_uses_the_compiled_codec(msg: cantools.database.Message) -> None:
    """Every message of the project's DBC files is one the compiled codec supports
    (little-endian integer signals, no multiplexing), so no frame takes the slow path."""
    assert supports(msg)


def _physical(msg: cantools.database.Message, draw: st.DrawFn) -> dict[str, float]:
    """Values on each signal's grid within its [min|max] (cantools' strict range)."""
    out: dict[str, float] = {}
    for s in msg.signals:
        if s.name == "Crc":
            continue
        lo_b, hi_b = raw_bounds(s)
        lo = max(s.minimum, lo_b) if s.minimum is not None else lo_b
        hi = min(s.maximum, hi_b) if s.maximum is not None else hi_b
        r_lo = math.ceil((lo - s.offset) / s.scale - 1e-9)
        r_hi = math.floor((hi - s.offset) / s.scale + 1e-9)
        raw = draw(st.integers(r_lo, r_hi))
        jitter = draw(st.floats(-0.49, 0.49))  # off-grid values round like cantools
        out[s.name] = min(max((raw + jitter) * s.scale + s.offset, lo), hi)
    return out


@SETTINGS
@given(st.sampled_from(MESSAGES), st.data())
def test_strict_encode_equals_cantools(msg: cantools.database.Message, data: st.DataObject) -> None:
    """In-range values: the compiled encoder's bytes are cantools' ``encode(strict=True)``
    bytes (CRC byte aside, which both leave 0)."""
    values = _physical(msg, data.draw)
    ref = msg.encode({**values, "Crc": 0}, strict=True, padding=False)
    assert CompiledMessageCodec(msg).encode(values, strict=True) == ref[:-1]
    assert ref[-1] == 0


@SETTINGS
@given(st.sampled_from(MESSAGES), st.data())
def test_decode_equals_cantools(msg: cantools.database.Message, data: st.DataObject) -> None:
    """Arbitrary bytes of the message's length: same signal values (and int/float types)
    as cantools' ``decode(scaling=True)``."""
    raw = data.draw(st.binary(min_size=msg.length, max_size=msg.length))
    ref = msg.decode(raw, decode_choices=False, scaling=True)
    got = CompiledMessageCodec(msg).decode(raw)
    assert list(got) == list(ref)
    for k, v in ref.items():
        assert got[k] == v and type(got[k]) is type(v), k


@SETTINGS
@given(
    st.sampled_from(MESSAGES),
    st.data(),
    st.floats(allow_nan=True, allow_infinity=True, width=64),
)
def test_lenient_encode_equals_clipped_cantools(
    msg: cantools.database.Message, data: st.DataObject, wild: float
) -> None:
    """Non-strict (device side): any value, NaN and infinities included, is clipped to what
    the bits hold and encodes to cantools' bytes for the clipped values."""
    values = _physical(msg, data.draw)
    names = [s.name for s in msg.signals if s.name != "Crc"]
    values[data.draw(st.sampled_from(names))] = wild
    bounds = {s.name: raw_bounds(s) for s in msg.signals}
    clipped = {k: clip(v, *bounds[k]) for k, v in values.items()}
    ref = msg.encode({**clipped, "Crc": 0}, strict=False, padding=False)
    assert CompiledMessageCodec(msg).encode(values, strict=False) == ref[:-1]
    assert CantoolsMessageCodec(msg).encode(values, strict=False) == ref[:-1]


@SETTINGS
@given(st.sampled_from(MESSAGES), st.data(), st.floats(allow_nan=True, allow_infinity=True))
def test_strict_rejects_what_cantools_rejects(
    msg: cantools.database.Message, data: st.DataObject, wild: float
) -> None:
    """Strict mode: a value cantools refuses (outside [min|max] beyond its 1e-6-step
    tolerance, NaN, infinite) raises ValueError naming the signal; one it takes encodes."""
    values = _physical(msg, data.draw)
    names = [s.name for s in msg.signals if s.name != "Crc"]
    name = data.draw(st.sampled_from(names))
    values[name] = wild
    try:
        ref: bytes | None = msg.encode({**values, "Crc": 0}, strict=True, padding=False)
    except (cantools.database.EncodeError, ValueError, OverflowError):
        ref = None
    codec = CompiledMessageCodec(msg)
    if ref is None:
        with pytest.raises((ValueError, OverflowError)):
            codec.encode(values, strict=True)
    else:
        assert codec.encode(values, strict=True) == ref[:-1]


def test_unknown_signal_is_an_error_naming_it() -> None:
    """A signal the message does not have is refused with its name, in both modes."""
    codec = CompiledMessageCodec(MESSAGES[0])
    for strict in (True, False):
        with pytest.raises(ValueError, match="Bogus"):
            codec.encode({"Bogus": 1.0}, strict=strict)


MEMO_CODEC = CanCodec()
REF_CODEC = CanCodec()  # a second instance: its memos never saw MEMO_CODEC's calls
#: the messages the codec names (node instances are reached as ``node`` of their base)
NAMES = sorted(m.name for m in MEMO_CODEC.db.messages if not m.frame_id & NODE_MASK)


@SETTINGS
@given(st.sampled_from(NAMES), st.integers(0, 15), st.data())
def test_memoised_frames_equal_fresh_ones(name: str, node: int, data: st.DataObject) -> None:
    """The codec's memos are exact: encoding the same values again (a memo hit) and
    decoding the same frame again give what a fresh codec computes, and a caller
    mutating the decoded signals does not change what the next decode returns."""
    msg = MEMO_CODEC.message(name)
    values = _physical(msg, data.draw)
    first = MEMO_CODEC.encode(name, node, values)
    again = MEMO_CODEC.encode(name, node, dict(values))
    fresh = REF_CODEC.encode(name, node, values)
    assert first == again == fresh
    d1 = MEMO_CODEC.decode(first)
    d1.signals.clear()
    d2 = MEMO_CODEC.decode(fresh)
    assert d2.signals == REF_CODEC.decode(fresh).signals != {}


def test_c_crc_routine_matches_crcmod() -> None:
    """crcmod's C routine called directly gives crcmod's CRC-8 (check value 0xF4 for
    b"123456789", CRC catalogue) and the same chained value as id bytes + data."""
    fun, table = c_crc(CRC8)  # type: ignore[misc]
    assert fun(b"123456789", 0, table) == 0xF4
    assert fun(b"data", CRC8(b"\x10\x01"), table) == CRC8(b"\x10\x01data")
