"""Telemetry and events as PUS structures: one wire type per channel and event field.

Housekeeping (PUS TM[3,25]): each component has one *structure*, structure id (SID) = its
component id, holding every telemetry channel it declares, ordered by local id, each in
the one wire type :data:`WIRE_TYPE` gives its :class:`~fsw.core.telemetry.TlmType`. On
the wire (``drivers.ccsds.pus.encode_structure``): SID u16, a u64 validity mask (bit
``i`` set when parameter ``i`` holds a value in this report: written at least once and
representable), then the values without type codes. A parameter without a value is sent
as its type's :data:`FILL` value with its bit clear. ``str`` is a u16 byte count + UTF-8
(at most :data:`STR_MAX_BYTES`); a ``record`` is its compact JSON text as ``str`` (at
most :data:`RECORD_MAX_BYTES`, a longer one goes out invalid).

Events (PUS TM[5,x]): the named fields of the format string are the event's parameters,
in order; a field formatted as a float (``{x:.1f}``, ``e``, ``g``, ``%``) is ``f64``, one
formatted as an integer (``d``, ``x``, ``o``, ``b``, ``n``, ``c``) is ``i64``, any other
is ``str`` (its ``str()``, or ``repr()`` under ``!r``), at most :data:`EVENT_STR_MAX_BYTES`.

Pure: imports nothing outside ``fsw.core``; the ground reads the same layout from the
exported dictionary (:func:`structure_layout`, :func:`event_arg_types`).
"""

from __future__ import annotations

import json
import math
import string
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from fsw.core.telemetry import Channel, TelemetrySpec, TelemetryStore, TlmType

#: channel type -> its one wire type
WIRE_TYPE: dict[TlmType, str] = {
    TlmType.F64: "f64",
    TlmType.I64: "i64",
    TlmType.U64: "u64",
    TlmType.BOOL: "bool",
    TlmType.STR: "str",
    TlmType.RECORD: "str",
}
#: value sent for a parameter without a value (its validity bit clear)
FILL: dict[str, Any] = {"f64": math.nan, "i64": 0, "u64": 0, "bool": False, "str": ""}
STR_MAX_BYTES = 200
RECORD_MAX_BYTES = 400
EVENT_STR_MAX_BYTES = 160
#: most bytes of a structure's source data (SID + mask + values): one 1024 B radio
#: packet with the TM headers and CRC around it, with margin
STRUCTURE_MAX_BYTES = 960
_FIXED_BYTES = {"f64": 8, "i64": 8, "u64": 8, "bool": 1}
#: most parameters per structure (bits of the validity mask)
MAX_STRUCTURE_PARAMS = 64
#: structure ids from here on are id-tagged (crosslink, map parts), never a component's
TAGGED_SID_MIN = 0xC0
_I64 = (-(2**63), 2**63 - 1)
_FLOAT_SPECS = frozenset("eEfFgG%")
_INT_SPECS = frozenset("dxXobnc")


def structure_id(component_id: int) -> int:
    """SID of a component's housekeeping structure (= its id, below the tagged range)."""
    if not 1 <= component_id < TAGGED_SID_MIN:
        raise ValueError(f"component id 0x{component_id:02x}: no structure id below 0xC0")
    return component_id


def structure_layout(telemetry: Mapping[str, TelemetrySpec]) -> list[tuple[str, TelemetrySpec]]:
    """(attribute, spec) of a component's channels in structure order (by local id)."""
    layout = sorted(telemetry.items(), key=lambda item: item[1].local_id)
    if len(layout) > MAX_STRUCTURE_PARAMS:
        raise ValueError(f"{len(layout)} channels > {MAX_STRUCTURE_PARAMS} in one structure")
    return layout


def _utf8_prefix(text: str, max_bytes: int) -> str:
    data = text.encode("utf-8")
    if len(data) <= max_bytes:
        return text
    return data[:max_bytes].decode("utf-8", errors="ignore")


def wire_value(spec: TelemetrySpec, value: Any) -> tuple[str, Any, bool]:
    """(wire type, value, valid) of one channel value; invalid ones carry the fill."""
    wire = WIRE_TYPE[spec.type]
    if value is None:
        return wire, FILL[wire], False
    try:
        if wire == "f64":
            return wire, float(value), True
        if wire == "bool":
            return wire, bool(value), True
        if wire in ("i64", "u64"):
            number = int(value)
            lo, hi = _I64 if wire == "i64" else (0, 2**64 - 1)
            return (wire, number, True) if lo <= number <= hi else (wire, 0, False)
    except (TypeError, ValueError, OverflowError):
        return wire, FILL[wire], False
    if spec.type is TlmType.RECORD:
        text = json.dumps(value, separators=(",", ":"), default=str)
        if len(text.encode("utf-8")) > RECORD_MAX_BYTES:
            return wire, "", False
        return wire, text, True
    return wire, _utf8_prefix(str(value), STR_MAX_BYTES), True


def event_arg_types(fmt: str) -> tuple[str, ...]:
    """Wire type of each named field of an event format, in field order (see module)."""
    types: dict[str, str] = {}
    for _, name, spec, conversion in string.Formatter().parse(fmt):
        if not name:
            continue
        root = name.split(".")[0].split("[")[0]
        if root in types:
            continue
        kind = spec[-1] if spec else ""
        if conversion or name != root:
            types[root] = "str"
        elif kind in _FLOAT_SPECS:
            types[root] = "f64"
        elif kind in _INT_SPECS:
            types[root] = "i64"
        else:
            types[root] = "str"
    return tuple(types.values())


def event_wire_args(
    fields: Sequence[str], types: Sequence[str], args: Mapping[str, Any], fmt: str = ""
) -> list[tuple[str, Any]]:
    """The event's parameters as (wire type, value), one per declared field: a missing
    or unconvertible number goes out as NaN (f64) or 0 (i64)."""
    repr_fields = {n for _, n, _, c in string.Formatter().parse(fmt) if n and c == "r"}
    out: list[tuple[str, Any]] = []
    for name, wire in zip(fields, types, strict=True):
        value = args.get(name)
        if wire == "f64":
            try:
                out.append((wire, float(value)))  # type: ignore[arg-type]
            except (TypeError, ValueError):
                out.append((wire, math.nan))
        elif wire == "i64":
            ok = isinstance(value, int) and _I64[0] <= value <= _I64[1]
            out.append((wire, int(value) if ok else 0))  # type: ignore[arg-type]
        else:
            text = repr(value) if name in repr_fields else str(value)
            out.append((wire, _utf8_prefix(text, EVENT_STR_MAX_BYTES)))
    return out


@dataclass(slots=True)
class Structure:
    """One component's housekeeping structure: its SID and channels in order."""

    sid: int
    component: str
    channels: list[Channel]
    last_sent: tuple[int, ...] | None = None

    def changed(self) -> bool:
        """Any channel written since this structure last went out."""
        return self.last_sent != tuple(ch.seq for ch in self.channels)

    def pack(self) -> tuple[int, list[tuple[str, Any]]]:
        """(validity mask, [(wire type, value)]) of the channels' latest values, at most
        :data:`STRUCTURE_MAX_BYTES` in all: strings share what the fixed-size values
        leave, in order; a ``str`` is cut to fit, a record that does not fit is invalid."""
        packed = [wire_value(ch.spec, ch.value) for ch in self.channels]
        budget = STRUCTURE_MAX_BYTES - 10
        budget -= sum(_FIXED_BYTES.get(w, 2) for w, _, _ in packed)
        mask, values = 0, []
        for i, (ch, (wire, value, valid)) in enumerate(zip(self.channels, packed, strict=True)):
            if wire == "str":
                size = len(value.encode("utf-8"))
                if size > budget and ch.spec.type is TlmType.RECORD:
                    value, valid = "", False
                elif size > budget:
                    value = _utf8_prefix(value, max(budget, 0))
                budget -= len(value.encode("utf-8"))
            values.append((wire, value))
            if valid:
                mask |= 1 << i
        self.last_sent = tuple(ch.seq for ch in self.channels)
        return mask, values


def build_structures(components: Iterable[Any], telemetry: TelemetryStore) -> list[Structure]:
    """One :class:`Structure` per component with telemetry (``component.TELEMETRY``,
    ``component.gid``, ``component.component_id``, ``component.name``), by SID."""
    out = []
    for comp in components:
        layout = structure_layout(comp.TELEMETRY)
        if not layout:
            continue
        channels = [telemetry.channel(comp.gid(spec)) for _, spec in layout]
        out.append(Structure(structure_id(comp.component_id), comp.name, channels))
    return sorted(out, key=lambda s: s.sid)
