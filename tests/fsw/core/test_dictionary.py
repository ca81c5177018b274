"""Dictionary: every declaration exported once with stable ids, types, units, ranges."""

from __future__ import annotations

import pytest

from fsw.core.commands import Arg, CommandArgs, command
from fsw.core.component import Component
from fsw.core.dictionary import Dictionary
from fsw.core.events import EventSpec, Severity
from fsw.core.executive import CORE_COMPONENTS, FlightCore
from fsw.core.parameters import ParameterSpec
from fsw.core.telemetry import Limits, TelemetrySpec, TlmType


class PointArgs(CommandArgs):
    angle_rad: float = Arg(ge=-3.2, le=3.2, units="rad")


class Pointer(Component):
    NAME = "pointer"
    ID = 0x30
    ERROR = TelemetrySpec(1, TlmType.F64, "rad", "pointing error", Limits(red_high=0.1))
    SLEW_DONE = EventSpec(1, Severity.INFO, "slew done in {t_s:.1f} s")
    GAIN = ParameterSpec(1, 1.5, ge=0.0, le=5.0, units="1/s")

    @command(7, PointArgs)
    def point(self, args: PointArgs) -> None:
        """Point the boresight."""


def test_core_dictionary_is_complete_unique_and_stable() -> None:
    """All core components appear; ids are component*256+local and unique per kind; two
    exports (and the exports of a running core) are identical, CRC included."""
    a = Dictionary(CORE_COMPONENTS).export()
    b = Dictionary(CORE_COMPONENTS).export()
    assert a == b
    names = {c["name"] for c in a["components"]}
    assert names == {"scheduler", "cmd", "params", "modes", "health", "sequencer"}
    for kind, key in (("commands", "opcode"), ("telemetry", "id"), ("events", "id")):
        ids = [e[key] for e in a[kind]]
        assert len(ids) == len(set(ids)), kind
    set_mode = next(c for c in a["commands"] if c["name"] == "modes.SET_MODE")
    assert set_mode["opcode"] == 0x0401
    assert set_mode["args"][0]["type"] == "enum" and "SAFE" in set_mode["args"][0]["values"]
    assert FlightCore().dictionary() == a


def test_app_declarations_are_exported_with_units_and_ranges() -> None:
    """An app's command/telemetry/event/parameter come out with ids, types, units, limits."""
    d = Dictionary([*CORE_COMPONENTS, Pointer]).export()
    cmd = next(c for c in d["commands"] if c["name"] == "pointer.POINT")
    assert cmd["opcode"] == 0x3007 and cmd["description"] == "Point the boresight."
    assert (cmd["args"][0]["min"], cmd["args"][0]["max"], cmd["args"][0]["units"]) == (
        -3.2,
        3.2,
        "rad",
    )
    tlm = next(t for t in d["telemetry"] if t["name"] == "pointer.ERROR")
    assert tlm["id"] == 0x3001 and tlm["units"] == "rad" and tlm["limits"]["red_high"] == 0.1
    evt = next(e for e in d["events"] if e["name"] == "pointer.SLEW_DONE")
    assert evt["severity"] == "INFO" and evt["fields"] == ["t_s"]
    prm = next(p for p in d["parameters"] if p["name"] == "pointer.GAIN")
    assert (prm["type"], prm["default"], prm["min"], prm["max"]) == ("f64", 1.5, 0.0, 5.0)
    assert d["crc32"] != Dictionary(CORE_COMPONENTS).export()["crc32"]


def test_clashing_component_ids_or_names_are_refused() -> None:
    """Two components may not share an id or a name."""

    class Clash(Component):
        NAME = "clash"
        ID = 0x04  # the mode manager's

    with pytest.raises(ValueError, match="component id 0x04 of 'clash' is already 'modes'"):
        Dictionary([*CORE_COMPONENTS, Clash])
    core = FlightCore()
    with pytest.raises(ValueError, match="already 'modes'"):
        core.add_component(Clash(core.services))


def test_two_instances_of_one_component_get_their_own_ids() -> None:
    """One class, two instances (e.g. two wheels) with their own name and id: separate
    channels, parameters and opcodes, all in the dictionary."""
    core = FlightCore()
    a = core.add_component(Pointer(core.services, name="pointer_a", id=0x31))
    b = core.add_component(Pointer(core.services, name="pointer_b", id=0x32))
    a.set_tlm(Pointer.ERROR, 0.01)
    assert core.telemetry.channel(0x3101).value == 0.01
    assert core.telemetry.channel("pointer_b.ERROR").value is None
    core.parameters.set("pointer_b.GAIN", 2.0)
    assert (a.param(Pointer.GAIN), b.param(Pointer.GAIN)) == (1.5, 2.0)
    opcodes = {c["name"]: c["opcode"] for c in core.dictionary()["commands"]}
    assert opcodes["pointer_a.POINT"] == 0x3107 and opcodes["pointer_b.POINT"] == 0x3207
    assert core.command(0x3207, {"angle_rad": 1.0}).ok
