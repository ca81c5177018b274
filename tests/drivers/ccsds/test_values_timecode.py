"""Typed values and CDS time codes: exact round trips, and only DecodeError for bad bytes.

Reference: the encodings are defined in drivers/ccsds/values.py and CCSDS 301.0-B-4
§3.3 (CDS); round-trip identity and canonical re-encoding are the facts tested.
"""

import math
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.ccsds.errors import DecodeError, DecodeReason
from drivers.ccsds.timecode import MAX_T_S, decode_time, encode_time
from drivers.ccsds.values import (
    canonical_type,
    decode_value,
    decode_values,
    encode_value,
    encode_values,
    values_equal,
)

typed_value = st.one_of(
    st.tuples(st.just("bool"), st.booleans()),
    st.tuples(st.just("u8"), st.integers(0, 255)),
    st.tuples(st.just("u64"), st.integers(0, 2**64 - 1)),
    st.tuples(st.just("i16"), st.integers(-(2**15), 2**15 - 1)),
    st.tuples(st.just("i64"), st.integers(-(2**63), 2**63 - 1)),
    st.tuples(st.just("f64"), st.floats(allow_nan=False)),
    st.tuples(st.just("f32"), st.floats(width=32, allow_nan=False)),
    st.tuples(st.just("str"), st.text(max_size=40)),
    st.tuples(st.just("bytes"), st.binary(max_size=40)),
)


@settings(deadline=None)
@given(st.lists(typed_value, max_size=8))
def test_values_round_trip_exactly(items):
    """decode(encode(v)) == v for every wire type (f32 values drawn exactly representable)."""
    assert values_equal(decode_values(encode_values(items)), items)


@settings(deadline=None)
@given(st.binary(max_size=64))
def test_random_bytes_give_values_or_decode_error(data):
    """Random bytes either decode to values whose encoding is those very bytes, or raise
    DecodeError: a decoder never invents a different value."""
    try:
        items = decode_values(data)
    except DecodeError as error:
        assert isinstance(error.reason, DecodeReason)
        return
    if not any(isinstance(v, float) and math.isnan(v) for _, v in items):
        assert encode_values(items) == data


@settings(deadline=None)
@given(st.lists(typed_value, min_size=1, max_size=4), st.data())
def test_truncated_values_are_decode_errors(items, data):
    """Cutting an encoding anywhere inside its last value is always a TRUNCATED error."""
    raw = encode_values(items)
    last = encode_values(items[-1:])
    cut = data.draw(st.integers(len(raw) - len(last) + 1, len(raw) - 1))
    with pytest.raises(DecodeError) as info:
        decode_values(raw[:cut])
    assert info.value.reason == DecodeReason.TRUNCATED


@pytest.mark.parametrize(
    ("type_name", "value"),
    [("u8", 256), ("u8", -1), ("i8", 128), ("bool", 2), ("u16", 1.5), ("str", 3), ("f32", 1e39)],
)
def test_out_of_range_values_are_refused(type_name, value):
    """Values that do not fit their type raise ValueError naming the value."""
    with pytest.raises(ValueError, match=str(value).split("e")[0]):
        encode_value(type_name, value)


def test_type_aliases_and_unknown_type():
    """Common spellings map to the wire types; an unknown one names the accepted set."""
    assert canonical_type("UINT16") == "u16" and canonical_type("double") == "f64"
    with pytest.raises(ValueError, match="quaternion"):
        canonical_type("quaternion")


def test_bad_bool_byte_is_bad_value():
    with pytest.raises(DecodeError) as info:
        decode_value(bytes((0, 7)))
    assert info.value.reason == DecodeReason.BAD_VALUE


@settings(deadline=None)
@given(st.integers(0, int(MAX_T_S * 1000)))
def test_time_code_round_trips_to_the_millisecond(ms):
    """CDS short keeps integer milliseconds exactly (CCSDS 301.0-B §3.3)."""
    assert decode_time(encode_time(ms / 1000.0)) == ms / 1000.0


def test_time_code_layout_and_range():
    """t_s = 1 day + 1.5 s → P-field 0x40, day = epoch + 1, ms = 1500 (big-endian)."""
    raw = encode_time(86_401.5)
    assert raw[0] == 0x40 and struct.unpack("!I", raw[3:]) == (1500,)
    for bad in (-1.0, math.nan, MAX_T_S + 1):
        with pytest.raises(ValueError, match="t_s"):
            encode_time(bad)


@settings(deadline=None, max_examples=200)
@given(st.binary(max_size=10))
def test_random_time_codes_decode_or_raise_decode_error(data):
    try:
        t = decode_time(data)
    except DecodeError as error:
        assert error.reason == DecodeReason.BAD_TIMECODE
    else:
        assert encode_time(t) == data[:7]
