"""Shared fixtures: a small flight dictionary in the exported JSON schema, keys, and
:func:`hk`, which packs channel values into the dictionary's PUS-3 structure."""

from typing import Any

import pytest

from drivers.ccsds.source import TelemetrySource
from ground.dictionary import Dictionary

DICTIONARY = {
    "commands": [
        {
            "component": "modes",
            "name": "SET_MODE",
            "opcode": 257,
            "description": "change mode",
            "args": [
                {"name": "mode", "type": "enum", "values": ["SAFE", "DETUMBLE", "CAPTURE"]},
                {
                    "name": "dwell_s",
                    "type": "f64",
                    "min": 0,
                    "max": 5,
                    "units": "s",
                    "required": False,
                    "default": 1.0,
                },
            ],
        },
        {
            "component": "adcs",
            "name": "SET_GAIN",
            "opcode": 513,
            "args": [
                {"name": "kp", "type": "f64", "ge": 0, "lt": 10},
                {"name": "axis", "type": "i64", "min": 0, "max": 2},
            ],
        },
        {
            "component": "disposal",
            "name": "INFLATE",
            "opcode": 1281,
            "critical": True,
            "args": [{"name": "valve", "type": "u8", "min": 1, "max": 2}],
        },
        {"component": "comms", "name": "NOOP", "opcode": 1537, "args": []},
    ],
    "telemetry": [
        {
            "component": "power",
            "name": "battery_v",
            "id": 769,
            "type": "f64",
            "units": "V",
            "limits": {"red_low": 6.0, "yellow_low": 6.6},
        },
        {"component": "power", "name": "soc", "id": 770, "type": "f64", "units": ""},
        {"component": "adcs", "name": "wheel_speed", "id": 514, "type": "f64", "units": "rad/s"},
        {"component": "modes", "name": "mode", "id": 258, "type": "str", "units": ""},
        {"component": "sched", "name": "overruns", "id": 2, "type": "u64", "units": ""},
    ],
    "events": [
        {
            "component": "sched",
            "name": "OVERRUN",
            "id": 3,
            "severity": "WARNING",
            "format": "task {task} overran by {late_s:.3f} s",
            "arg_types": ["str", "f64"],
        },
        {
            "component": "auth",
            "name": "TC_REJECTED",
            "id": 4,
            "severity": 3,
            "format": "telecommand rejected: {reason}",
            "arg_types": ["str"],
        },
    ],
    "parameters": [
        {"component": "adcs", "name": "kp", "id": 515, "default": 0.5, "ge": 0, "le": 10}
    ],
}

KEYS = {1: bytes(range(32)), 2: bytes(range(1, 33)), 3: bytes(range(2, 34))}


@pytest.fixture
def dictionary() -> Dictionary:
    return Dictionary.from_data(DICTIONARY, "test")


_FILL = {"f64": float("nan"), "str": "", "u64": 0, "i64": 0, "bool": False}


def hk(src: TelemetrySource, t_s: float, values: dict[int, Any]) -> bytes:
    """TM[3,25] of the structure holding the channels ``values`` names (by id, all in one
    structure): those valid, the structure's other parameters invalid fill."""
    d = Dictionary.from_data(DICTIONARY)
    sid = next(iter(values)) >> 8
    sdef = d.structure(sid)
    assert sdef is not None
    mask, out = 0, []
    for i, (name, wire) in enumerate(zip(sdef.parameters, sdef.types, strict=True)):
        cid = d.telemetry[name].id
        if cid in values:
            mask |= 1 << i
            out.append((wire, values[cid]))
        else:
            out.append((wire, _FILL[wire]))
    assert bin(mask).count("1") == len(values), "channels of several structures"
    return src.structure(t_s, sid, mask, out)
