"""PUS mapping of telemetry and events: one wire type per channel and event field."""

from __future__ import annotations

import math
from typing import Any

from drivers.ccsds import pus
from drivers.ccsds.packets import build_tm
from drivers.packet_link import MAX_PACKET
from fsw.core.clock import SimulatedClock
from fsw.core.component import global_id
from fsw.core.executive import FlightCore
from fsw.core.housekeeping import (
    RECORD_MAX_BYTES,
    STR_MAX_BYTES,
    STRUCTURE_MAX_BYTES,
    build_structures,
    event_arg_types,
    event_wire_args,
    wire_value,
)
from fsw.core.telemetry import TelemetrySpec, TelemetryStore, TlmType
from fsw.flight.module import components


def test_event_fields_get_their_type_from_the_format() -> None:
    assert event_arg_types("wheel {axis} saturated at {speed:.1f} rad/s") == ("str", "f64")
    assert event_arg_types("{n:d} of {m:x}, {v!r}, {h:.2e}, {p:.0%}") == (
        "i64", "i64", "str", "f64", "f64"
    )  # fmt: skip
    assert event_arg_types("{a} {a:.1f}") == ("str",)  # first use decides, one type


def test_event_values_always_go_out_in_the_declared_type() -> None:
    """Whatever the caller passed: a float field gets a float (NaN if not a number), a str
    field the text (repr under !r), never a second type on the wire."""
    fmt = "{v!r} at {speed:.1f} ({why})"
    fields, types = ("v", "speed", "why"), event_arg_types(fmt)
    out = event_wire_args(fields, types, {"v": "x", "speed": 3, "why": 7}, fmt)
    assert out == [("str", "'x'"), ("f64", 3.0), ("str", "7")]
    bad = event_wire_args(fields, types, {"speed": "fast"}, fmt)
    assert bad[1][0] == "f64" and math.isnan(bad[1][1]) and bad[0] == ("str", "None")


def test_channel_values_keep_their_declared_type() -> None:
    """A u64 channel written with a small int is still u64 (the issue: sent as u8 one
    time, u64 another); out of range or missing is invalid, never another type."""
    u64 = TelemetrySpec(1, TlmType.U64)
    assert wire_value(u64, 3) == ("u64", 3, True)
    assert wire_value(u64, -1) == ("u64", 0, False)
    assert wire_value(u64, None) == ("u64", 0, False)
    rec = TelemetrySpec(2, TlmType.RECORD)
    assert wire_value(rec, {"a": [1, 2]}) == ("str", '{"a":[1,2]}', True)
    assert wire_value(rec, "x" * RECORD_MAX_BYTES)[2] is False  # too long: invalid
    assert wire_value(TelemetrySpec(3, TlmType.STR), "é" * 200)[1].encode() == "é".encode() * (
        STR_MAX_BYTES // 2
    )


class _Declared:
    """A component class seen as ``build_structures`` sees an instance."""

    def __init__(self, cls: Any) -> None:
        self.TELEMETRY, self.name, self.component_id = cls.TELEMETRY, cls.NAME, cls.ID

    def gid(self, spec: TelemetrySpec) -> int:
        return global_id(self.component_id, spec.local_id)


def test_every_structure_of_the_flight_dictionary_fits_one_radio_packet() -> None:
    """Every channel of a real module at its longest value (strings and records at their
    caps): every component's packed structure stays within STRUCTURE_MAX_BYTES, and the
    encoded TM packet within the radio's 1024 B."""
    store = TelemetryStore(SimulatedClock())
    comps = [_Declared(cls) for cls in components()]
    for comp in comps:
        for attr, spec in comp.TELEMETRY.items():
            long = {TlmType.STR: "s" * 500, TlmType.RECORD: ["r" * 50] * 20}.get(spec.type, 1)
            store.register(comp.gid(spec), f"{comp.name}.{attr}", spec).set(long)
    structures = build_structures(comps, store)
    assert {s.sid for s in structures} == {c.component_id for c in comps if c.TELEMETRY}
    assert {"adcs", "mapping", "comms", "swarm"} <= {s.component for s in structures}
    for s in structures:
        mask, values = s.pack()
        body = pus.encode_structure(s.sid, mask, values)
        assert len(body) <= STRUCTURE_MAX_BYTES, s.component
        assert len(build_tm(1, 0, 3, 25, 0.0, body)) <= MAX_PACKET
        numbers = [i for i, (w, _) in enumerate(values) if w != "str"]
        assert all(mask >> i & 1 for i in numbers)  # only strings ever give way


def test_structure_is_resent_only_after_a_write() -> None:
    core = FlightCore({"module_id": 1})
    (s,) = [x for x in build_structures(core.components, core.telemetry) if x.component == "modes"]
    assert s.changed()
    s.pack()
    assert not s.changed()
    core.telemetry.channel("modes.REJECTED_COUNT").set(1)
    assert s.changed()
