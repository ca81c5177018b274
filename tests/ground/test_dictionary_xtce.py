"""Dictionary loading/validation and the XTCE export.

References: the loader schema in ground/dictionary.py; XTCE 1.2 (OMG, namespace
http://www.omg.org/spec/XTCE/20180204) element names; well-formedness checked by
re-parsing with the stdlib XML parser (an independent reader of the bytes written).
"""

import contextlib
import xml.etree.ElementTree as ET

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ground.dictionary import Dictionary
from ground.xtce import XTCE_NS, mdb_names, write_xtce
from tests.ground.conftest import DICTIONARY

NS = {"x": XTCE_NS}


def test_commands_validate_and_encode(dictionary):
    cmd, wire = dictionary.encode_args("modes.SET_MODE", ["CAPTURE", "dwell_s=2.5"])
    assert cmd.opcode == 257 and wire == [("str", "CAPTURE"), ("f64", 2.5)]
    _, wire = dictionary.encode_args("modes.SET_MODE", {"mode": "SAFE"})
    assert wire == [("str", "SAFE"), ("f64", 1.0)]  # default filled in
    _, wire = dictionary.encode_args("disposal.inflate", ["valve=2"])  # case-insensitive
    assert wire == [("u8", 2)]


@pytest.mark.parametrize(
    ("name", "args", "match"),
    [
        ("modes.SET_MODE", ["CRUISE"], r"'mode' = 'CRUISE': expected one of"),
        ("modes.SET_MODE", ["SAFE", "dwell_s=7.5"], r"'dwell_s' = '7.5': out of range \[0, 5\] s"),
        ("adcs.SET_GAIN", ["kp=10", "axis=0"], r"'kp' = '10': out of range \[0, 10\)"),
        ("adcs.SET_GAIN", ["kp=1", "axis=x"], r"'axis' = 'x': expected an integer"),
        ("adcs.SET_GAIN", ["kp=1"], r"'axis' is required"),
        ("adcs.SET_GAIN", ["kp=1", "axis=1", "roll=2"], r"unknown argument\(s\) \['roll'\]"),
        ("disposal.INFLATE", ["valve=300"], r"outside the u8 range \[0, 255\]"),
        ("disposal.INFLATE", ["valve=3"], r"out of range \[1, 2\]"),
        ("adcs.SET_GAIN", ["kp=nan", "axis=1"], r"finite"),
        ("nope.CMD", [], r"'nope.CMD' is not in the dictionary"),
    ],
)
def test_bad_commands_are_refused_with_named_errors(dictionary, name, args, match):
    with pytest.raises(ValueError, match=match):
        dictionary.encode_args(name, args)


@settings(deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True), st.integers(-5, 5))
def test_argument_validator_accepts_exactly_the_declared_ranges(kp, axis):
    """Property: SET_GAIN is accepted iff 0 <= kp < 10 (finite) and 0 <= axis <= 2."""
    d = Dictionary.from_data(DICTIONARY)
    expected = (0 <= kp < 10) and 0 <= axis <= 2
    try:
        d.encode_args("adcs.SET_GAIN", {"kp": kp, "axis": axis})
    except ValueError:
        assert not expected
    else:
        assert expected


def test_telemetry_decoded_with_names_and_units(dictionary):
    s = dictionary.decode_sample(769, "f64", 7.2)
    assert (s.channel, s.units, s.value, s.known) == ("power.battery_v", "V", 7.2, True)
    with pytest.raises(ValueError, match="is f64, received str"):
        dictionary.decode_sample(769, "str", "x")
    assert dictionary.event_text(3, ["adcs", 0.5]) == (
        "sched.OVERRUN",
        "WARNING",
        "task adcs overran by 0.500 s",
    )


def test_alternative_layouts_and_bad_dictionaries():
    d = Dictionary.from_data(
        {
            "dictionary": {
                "commands": {"a.X": {"id": 5, "args": []}},
                "channels": {"a.y": {"id": 1, "type": "F64"}},
            }
        }
    )
    assert d.command("a.X").opcode == 5 and d.channel("a.y").type == "f64"
    with pytest.raises(ValueError, match="duplicate command opcode 5"):
        Dictionary.from_data({"commands": [{"name": "a", "opcode": 5}, {"name": "b", "opcode": 5}]})
    with pytest.raises(ValueError, match="quaternion"):
        Dictionary.from_data({"telemetry": [{"name": "q", "id": 1, "type": "quaternion"}]})


def test_xtce_is_well_formed_and_complete(dictionary, tmp_path):
    """Every channel and command of the dictionary under every module's space system,
    with units; enum arguments list their labels; critical commands are critical."""
    from tests.ground.test_xtce_yamcs import mdb_names_from_xml

    path = write_xtce(dictionary, tmp_path / "bolas.xtce.xml")
    root = ET.parse(path).getroot()
    assert root.tag == f"{{{XTCE_NS}}}SpaceSystem"
    assert mdb_names_from_xml(path) == mdb_names(dictionary)
    battery = next(
        t for t in root.iter(f"{{{XTCE_NS}}}FloatParameterType") if t.get("name") == "battery_v"
    )
    assert battery.find("x:UnitSet/x:Unit", NS).text == "V"
    set_mode = next(
        c for c in root.iter(f"{{{XTCE_NS}}}MetaCommand") if c.get("name") == "SET_MODE"
    )
    assert [a.get("name") for a in set_mode.findall("x:ArgumentList/x:Argument", NS)] == [
        "mode",
        "dwell_s",
    ]
    inflate = next(c for c in root.iter(f"{{{XTCE_NS}}}MetaCommand") if c.get("name") == "INFLATE")
    assert inflate.find("x:DefaultSignificance", NS).get("consequenceLevel") == "critical"


def test_the_real_flight_dictionary_loads_validates_and_exports(tmp_path, capsys):
    """The dictionary written by `bolas fsw dictionary` (the flight exporter itself) loads,
    its union-typed SET_PARAM argument picks the wire type from the value, and every
    command and channel appears in the XTCE export."""
    from bolas.cli import main

    path = tmp_path / "fsw.json"
    assert main(["fsw", "dictionary", "--out", str(path), "--json"]) == 0
    capsys.readouterr()
    d = Dictionary.load(path)
    assert len(d.commands) > 0 and len(d.telemetry) > 0
    if "params.SET_PARAM" in d.commands:
        assert d.encode_args("params.SET_PARAM", ["a.B", "value=3"])[1][1] == ("i64", 3)
        assert d.encode_args("params.SET_PARAM", ["a.B", "value=0.5"])[1][1] == ("f64", 0.5)
        assert d.encode_args("params.SET_PARAM", ["a.B", "value=true"])[1][1] == ("bool", True)
    from tests.ground.test_xtce_yamcs import mdb_names_from_xml

    assert mdb_names_from_xml(write_xtce(d, tmp_path / "x.xml")) == mdb_names(d)


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**40), 2**40) | st.floats() | st.text(max_size=8),
    lambda children: (
        st.lists(children, max_size=4)
        | st.dictionaries(
            st.sampled_from(
                [
                    "name",
                    "id",
                    "opcode",
                    "type",
                    "args",
                    "values",
                    "min",
                    "max",
                    "units",
                    "severity",
                    "component",
                    "x",
                ]
            ),
            children,
            max_size=5,
        )
    ),
    max_leaves=20,
)


@settings(deadline=None, max_examples=300)
@given(
    st.dictionaries(
        st.sampled_from(
            ["commands", "telemetry", "events", "parameters", "channels", "dictionary"]
        ),
        json_values,
        max_size=4,
    )
)
def test_dictionary_loader_on_random_json_gives_a_dictionary_or_value_error(data):
    """The loader (a validator of exported data) never raises anything but ValueError."""
    with contextlib.suppress(ValueError):
        Dictionary.from_data(data)


_WIRE_TYPES = ["bool", "u8", "u16", "u32", "u64", "i8", "i16", "i32", "i64", "f32", "f64",
               "str", "bytes"]  # fmt: skip


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)  # read-only fixture
@given(data=st.data())
def test_sample_meta_is_what_decode_sample_names(dictionary, data):
    """``Dictionary.sample_meta`` (memoised per channel id and wire type, as the station
    reads every HK sample). Reference: ``decode_sample``: the same name and units for
    known and unknown ids, ``record`` for the record channels, and the same ``ValueError``
    text for a type that contradicts the dictionary — asked twice (memo filled, then read)."""
    ids = sorted({c.id for c in dictionary.telemetry.values()})
    cid = data.draw(st.one_of(st.sampled_from(ids), st.integers(0, 2**16 - 1)))
    wire = data.draw(st.sampled_from(_WIRE_TYPES))
    for _ in range(2):
        try:
            s = dictionary.decode_sample(cid, wire, 0)
        except ValueError as error:
            with pytest.raises(ValueError) as got:
                dictionary.sample_meta(cid, wire)
            assert str(got.value) == str(error)
            continue
        name, units, record = dictionary.sample_meta(cid, wire)
        chan = dictionary.channel_by_id(cid)
        assert (name, units) == (s.channel, s.units)
        assert record == (chan is not None and chan.type == "record")
