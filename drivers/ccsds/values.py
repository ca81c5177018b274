"""Typed values on the wire: telemetry samples, event arguments and command arguments.

Each value is sent as one type-code byte followed by its big-endian encoding, so every
packet decodes without the dictionary, and the ground can check the type it receives
against the dictionary's declaration.

========  ====  ===========================================
name      code  encoding
========  ====  ===========================================
bool      0     1 byte, 0 or 1 (anything else is rejected)
u8..u64   1-4   unsigned big-endian, 1/2/4/8 bytes
i8..i64   5-8   two's complement big-endian, 1/2/4/8 bytes
f32       9     IEEE-754 binary32 big-endian
f64       10    IEEE-754 binary64 big-endian
str       11    u16 length, then that many bytes of UTF-8
bytes     12    u16 length, then that many bytes
========  ====  ===========================================
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterable, Sequence
from typing import Any

from drivers.ccsds.errors import DecodeError, DecodeReason

#: canonical type name -> (type code, struct format or None for variable length)
TYPES: dict[str, tuple[int, str | None]] = {
    "bool": (0, "!B"),
    "u8": (1, "!B"),
    "u16": (2, "!H"),
    "u32": (3, "!I"),
    "u64": (4, "!Q"),
    "i8": (5, "!b"),
    "i16": (6, "!h"),
    "i32": (7, "!i"),
    "i64": (8, "!q"),
    "f32": (9, "!f"),
    "f64": (10, "!d"),
    "str": (11, None),
    "bytes": (12, None),
}
TYPE_OF_CODE: dict[int, str] = {code: name for name, (code, _) in TYPES.items()}

#: spellings other tools use (F Prime, numpy, XTCE-ish) -> canonical name
ALIASES: dict[str, str] = {
    "boolean": "bool",
    "uint8": "u8",
    "uint16": "u16",
    "uint32": "u32",
    "uint64": "u64",
    "int8": "i8",
    "int16": "i16",
    "int32": "i32",
    "int64": "i64",
    "int": "i64",
    "integer": "i64",
    "uint": "u64",
    "float32": "f32",
    "float64": "f64",
    "float": "f64",
    "double": "f64",
    "string": "str",
    "enum": "u32",
}

MAX_VARIABLE_LEN = 0xFFFF

_INT_RANGES: dict[str, tuple[int, int]] = {
    "u8": (0, 2**8 - 1),
    "u16": (0, 2**16 - 1),
    "u32": (0, 2**32 - 1),
    "u64": (0, 2**64 - 1),
    "i8": (-(2**7), 2**7 - 1),
    "i16": (-(2**15), 2**15 - 1),
    "i32": (-(2**31), 2**31 - 1),
    "i64": (-(2**63), 2**63 - 1),
}


#: fixed-size types: their compiled ``struct.Struct`` (the formats of ``TYPES``)
_STRUCTS: dict[str, struct.Struct] = {
    name: struct.Struct(fmt) for name, (_, fmt) in TYPES.items() if fmt is not None
}


def canonical_type(name: str) -> str:
    """The canonical type name for ``name`` (case-insensitive, aliases allowed).

    Raises ``ValueError`` naming the type and the accepted names.
    """
    if type(name) is str and name in TYPES:  # already canonical (what senders pass)
        return name
    key = str(name).strip().lower()
    key = ALIASES.get(key, key)
    if key not in TYPES:
        raise ValueError(f"type {name!r} is not a wire type; expected one of {sorted(TYPES)}")
    return key


def int_range(type_name: str) -> tuple[int, int] | None:
    """Inclusive (min, max) of an integer type, ``None`` for others."""
    return _INT_RANGES.get(canonical_type(type_name))


def encode_value(type_name: str, value: Any) -> bytes:
    """One value as type code + encoding. ``ValueError`` if it does not fit the type."""
    name = canonical_type(type_name)
    code, fmt = TYPES[name]
    if name == "bool":
        if not isinstance(value, bool | int) or int(value) not in (0, 1):
            raise ValueError(f"value {value!r} is not a bool")
        return bytes((code, int(value)))
    if name in _INT_RANGES:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise ValueError(f"value {value!r} is not an integer for type {name}")
        lo, hi = _INT_RANGES[name]
        if not lo <= value <= hi:
            raise ValueError(f"value {value} is outside {name} range [{lo}, {hi}]")
        assert fmt is not None
        return bytes((code,)) + struct.pack(fmt, value)
    if name in ("f32", "f64"):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"value {value!r} is not a number for type {name}")
        assert fmt is not None
        try:
            return bytes((code,)) + struct.pack(fmt, float(value))
        except OverflowError as error:
            raise ValueError(f"value {value!r} does not fit {name}") from error
    if name == "str":
        if not isinstance(value, str):
            raise ValueError(f"value {value!r} is not a string")
        data = value.encode("utf-8")
    else:
        if not isinstance(value, bytes | bytearray):
            raise ValueError(f"value {value!r} is not bytes")
        data = bytes(value)
    if len(data) > MAX_VARIABLE_LEN:
        raise ValueError(f"{name} value of {len(data)} bytes exceeds {MAX_VARIABLE_LEN}")
    return bytes((code,)) + struct.pack("!H", len(data)) + data


def decode_value(data: bytes, offset: int = 0) -> tuple[str, Any, int]:
    """Decode one value at ``offset``: returns (type name, value, next offset).

    Raises :class:`DecodeError` (TRUNCATED or BAD_VALUE) and nothing else.
    """
    if offset >= len(data):
        raise DecodeError(DecodeReason.TRUNCATED, f"no type code at offset {offset}")
    code = data[offset]
    name = TYPE_OF_CODE.get(code)
    if name is None:
        raise DecodeError(DecodeReason.BAD_VALUE, f"unknown type code {code} at offset {offset}")
    fixed = _STRUCTS.get(name)
    pos = offset + 1
    if fixed is not None:
        size = fixed.size
        if pos + size > len(data):
            raise DecodeError(DecodeReason.TRUNCATED, f"{name} at offset {offset} needs {size} B")
        (value,) = fixed.unpack_from(data, pos)
        if name == "bool":
            if value not in (0, 1):
                raise DecodeError(DecodeReason.BAD_VALUE, f"bool byte {value} is not 0 or 1")
            value = bool(value)
        return name, value, pos + size
    if pos + 2 > len(data):
        raise DecodeError(DecodeReason.TRUNCATED, f"{name} length at offset {offset}")
    (length,) = struct.unpack_from("!H", data, pos)
    pos += 2
    if pos + length > len(data):
        raise DecodeError(DecodeReason.TRUNCATED, f"{name} of {length} B at offset {offset}")
    raw = bytes(data[pos : pos + length])
    if name == "str":
        try:
            return name, raw.decode("utf-8"), pos + length
        except UnicodeDecodeError as error:
            raise DecodeError(DecodeReason.BAD_VALUE, f"str is not UTF-8: {error}") from None
    return name, raw, pos + length


def encode_plain(type_name: str, value: Any) -> bytes:
    """One value without its type code, for fixed layouts whose types the dictionary
    declares (PUS-3 structures, PUS-5 event parameters): the same big-endian encoding as
    :func:`encode_value` (``str``/``bytes``: u16 length, then the bytes)."""
    return encode_value(type_name, value)[1:]


def decode_plain(type_name: str, data: bytes, offset: int = 0) -> tuple[Any, int]:
    """Decode one value of the declared ``type_name`` at ``offset`` (no type code on the
    wire): returns (value, next offset). Raises :class:`DecodeError` and nothing else."""
    name = canonical_type(type_name)
    fixed = _STRUCTS.get(name)
    if fixed is not None:
        if offset + fixed.size > len(data):
            raise DecodeError(DecodeReason.TRUNCATED, f"{name} at offset {offset}")
        (value,) = fixed.unpack_from(data, offset)
        if name == "bool":
            if value not in (0, 1):
                raise DecodeError(DecodeReason.BAD_VALUE, f"bool byte {value} is not 0 or 1")
            value = bool(value)
        return value, offset + fixed.size
    if offset + 2 > len(data):
        raise DecodeError(DecodeReason.TRUNCATED, f"{name} length at offset {offset}")
    (length,) = struct.unpack_from("!H", data, offset)
    pos = offset + 2
    if pos + length > len(data):
        raise DecodeError(DecodeReason.TRUNCATED, f"{name} of {length} B at offset {offset}")
    raw = bytes(data[pos : pos + length])
    if name == "str":
        try:
            return raw.decode("utf-8"), pos + length
        except UnicodeDecodeError as error:
            raise DecodeError(DecodeReason.BAD_VALUE, f"str is not UTF-8: {error}") from None
    return raw, pos + length


def decode_plain_values(data: bytes, types: Sequence[str], offset: int = 0) -> list[Any]:
    """Values of the declared ``types`` in order from ``offset``, filling ``data`` exactly
    (anything left over is a TRAILING_BYTES :class:`DecodeError`)."""
    out = []
    for type_name in types:
        value, offset = decode_plain(type_name, data, offset)
        out.append(value)
    if offset != len(data):
        raise DecodeError(DecodeReason.TRAILING_BYTES, f"{len(data) - offset} B after the values")
    return out


def encode_values(items: Iterable[tuple[str, Any]]) -> bytes:
    """Concatenated (type, value) encodings."""
    return b"".join(encode_value(t, v) for t, v in items)


def decode_values(data: bytes, offset: int = 0) -> list[tuple[str, Any]]:
    """Every value from ``offset`` to the end; trailing garbage is a DecodeError."""
    out: list[tuple[str, Any]] = []
    while offset < len(data):
        name, value, offset = decode_value(data, offset)
        out.append((name, value))
    return out


def values_equal(a: Sequence[tuple[str, Any]], b: Sequence[tuple[str, Any]]) -> bool:
    """Equality that treats NaN == NaN (for round-trip tests of float samples)."""
    if len(a) != len(b):
        return False
    for (ta, va), (tb, vb) in zip(a, b, strict=True):
        if ta != tb:
            return False
        if isinstance(va, float) and isinstance(vb, float) and math.isnan(va) and math.isnan(vb):
            continue
        if va != vb:
            return False
    return True
