"""Export the flight dictionary as XTCE (OMG XML Telemetric and Command Exchange, v1.2).

One ``SpaceSystem`` named after the mission, with:

* ``TelemetryMetaData``: a ``ParameterTypeSet`` (one type per channel, with its
  ``UnitSet`` and data encoding), a ``ParameterSet`` (one ``Parameter`` per channel; the
  channel id is an ``AncillaryData`` entry ``channel_id``), and a ``ContainerSet`` with the
  PUS TM[3,25] housekeeping container (CCSDS APID per module is stated in
  ``AncillaryData``; samples are id-tagged, see ``drivers/ccsds/pus.py``).
* ``CommandMetaData``: an ``ArgumentTypeSet`` (ranges as ``ValidRange``, enums as
  ``EnumerationList``), and a ``MetaCommandSet`` (one ``MetaCommand`` per command, with
  its ``ArgumentList`` and a ``CommandContainer`` holding the fixed opcode and the
  arguments in order). Critical commands carry ``AncillaryData critical=true``.

Yamcs and OpenC3 COSMOS read this schema (namespace :data:`XTCE_NS`); the id-tagged
sample layout is ours, so a tool decodes packets with our codec or a custom algorithm.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from ground.dictionary import ArgDef, ChannelDef, Dictionary

XTCE_NS = "http://www.omg.org/spec/XTCE/20180204"

_ENCODING = {
    "bool": ("IntegerDataEncoding", {"sizeInBits": "8", "encoding": "unsigned"}),
    "u8": ("IntegerDataEncoding", {"sizeInBits": "8", "encoding": "unsigned"}),
    "u16": ("IntegerDataEncoding", {"sizeInBits": "16", "encoding": "unsigned"}),
    "u32": ("IntegerDataEncoding", {"sizeInBits": "32", "encoding": "unsigned"}),
    "u64": ("IntegerDataEncoding", {"sizeInBits": "64", "encoding": "unsigned"}),
    "i8": ("IntegerDataEncoding", {"sizeInBits": "8", "encoding": "twosComplement"}),
    "i16": ("IntegerDataEncoding", {"sizeInBits": "16", "encoding": "twosComplement"}),
    "i32": ("IntegerDataEncoding", {"sizeInBits": "32", "encoding": "twosComplement"}),
    "i64": ("IntegerDataEncoding", {"sizeInBits": "64", "encoding": "twosComplement"}),
    "f32": ("FloatDataEncoding", {"sizeInBits": "32", "encoding": "IEEE754_1985"}),
    "f64": ("FloatDataEncoding", {"sizeInBits": "64", "encoding": "IEEE754_1985"}),
}


def _name(text: str) -> str:
    """XTCE NameType: no '/', ':', '[', ']' or spaces; dots kept."""
    out = "".join(c if c.isalnum() or c in "._-" else "_" for c in text)
    return out or "_"


def _sub(parent: ET.Element, tag: str, **attrs: str) -> ET.Element:
    return ET.SubElement(parent, f"{{{XTCE_NS}}}{tag}", attrs)


def _units(parent: ET.Element, units: str) -> None:
    unit_set = _sub(parent, "UnitSet")
    if units:
        unit = _sub(unit_set, "Unit")
        unit.text = units


def _encoding(parent: ET.Element, type_name: str) -> None:
    if type_name in _ENCODING:
        tag, attrs = _ENCODING[type_name]
        _sub(parent, tag, **attrs)
    elif type_name == "bytes":  # u16 length prefix; the length is not a parameter
        enc = _sub(parent, "BinaryDataEncoding")
        dyn = _sub(_sub(enc, "SizeInBits"), "DynamicValue")
        _sub(dyn, "ParameterInstanceRef", parameterRef="_yamcs_ignore")
    else:  # str, record (JSON text): UTF-8 with a 16-bit leading size, as Yamcs documents
        enc = _sub(parent, "StringDataEncoding", encoding="UTF-8")
        var = _sub(enc, "Variable", maxSizeInBits=str(8 * 0xFFFF))
        dyn = _sub(var, "DynamicValue")
        _sub(dyn, "ParameterInstanceRef", parameterRef="_yamcs_ignore")
        _sub(var, "LeadingSize", sizeInBitsOfSizeTag="16")


def _kind(type_name: str) -> str:
    if type_name == "bool":
        return "Boolean"
    if type_name in ("f32", "f64"):
        return "Float"
    if type_name in _ENCODING:
        return "Integer"
    if type_name == "bytes":
        return "Binary"
    if type_name == "enum":
        return "Enumerated"
    return "String"


def _parameter_type(parent: ET.Element, chan: ChannelDef) -> str:
    type_name = f"{_name(chan.name)}_Type"
    kind = _kind(chan.type)
    attrs = {"name": type_name}
    if kind == "Float":
        attrs["sizeInBits"] = "64" if chan.type == "f64" else "32"
    if kind == "Integer":
        attrs["signed"] = "true" if chan.type.startswith("i") else "false"
        attrs["sizeInBits"] = chan.type[1:]
    el = _sub(parent, f"{kind}ParameterType", **attrs)
    if chan.description:
        el.set("shortDescription", chan.description[:80])
    _units(el, chan.units)
    _encoding(el, "str" if chan.type == "record" else chan.type)
    if chan.limits and kind in ("Float", "Integer"):
        alarm = _sub(_sub(el, "DefaultAlarm"), "StaticAlarmRanges")
        lim = chan.limits
        for level, lo, hi in (
            ("WarningRange", "yellow_low", "yellow_high"),
            ("CriticalRange", "red_low", "red_high"),
        ):
            bounds = {}
            low, high = lim.get(lo), lim.get(hi)
            if low is not None:
                bounds["minInclusive"] = repr(float(low))
            if high is not None:
                bounds["maxInclusive"] = repr(float(high))
            if bounds:
                _sub(alarm, level, **bounds)
    return type_name


def _argument_type(parent: ET.Element, command: str, arg: ArgDef) -> str:
    type_name = f"{_name(command)}.{_name(arg.name)}_Type"
    kind = _kind(arg.type)
    attrs = {"name": type_name}
    if kind == "Integer":
        attrs["signed"] = "true" if arg.type.startswith("i") else "false"
        attrs["sizeInBits"] = arg.type[1:]
    if kind == "Float":
        attrs["sizeInBits"] = "64" if arg.type == "f64" else "32"
    el = _sub(parent, f"{kind}ArgumentType", **attrs)
    _units(el, arg.units)
    _encoding(el, arg.wire_type())
    if kind == "Enumerated":
        values = _sub(el, "EnumerationList")
        for i, v in enumerate(arg.values or []):
            _sub(values, "Enumeration", value=str(i), label=str(v))
    if kind in ("Integer", "Float") and (arg.min is not None or arg.max is not None):
        rng = _sub(el, "ValidRangeSet")
        bounds = {}
        if arg.min is not None:
            bounds["minExclusive" if arg.min_exclusive else "minInclusive"] = repr(arg.min)
        if arg.max is not None:
            bounds["maxExclusive" if arg.max_exclusive else "maxInclusive"] = repr(arg.max)
        _sub(rng, "ValidRange", **bounds)
    return type_name


def to_xtce(dictionary: Dictionary, system: str = "Bolas", modules: int = 3) -> ET.ElementTree:
    """The dictionary as an XTCE element tree."""
    ET.register_namespace("xtce", XTCE_NS)
    root = ET.Element(f"{{{XTCE_NS}}}SpaceSystem", {"name": _name(system)})
    header = _sub(root, "Header", version="1", classification="NotClassified")
    header.set("validationStatus", "Working")
    anc = _sub(root, "AncillaryDataSet")
    for m in range(1, modules + 1):
        _sub(anc, "AncillaryData", name=f"apid.module{m}").text = str(m)

    tm = _sub(root, "TelemetryMetaData")
    ptypes, params = _sub(tm, "ParameterTypeSet"), _sub(tm, "ParameterSet")
    for chan in dictionary.telemetry.values():
        type_ref = _parameter_type(ptypes, chan)
        p = _sub(params, "Parameter", name=_name(chan.name), parameterTypeRef=type_ref)
        if chan.description:
            p.set("shortDescription", chan.description[:80])
        pa = _sub(p, "AncillaryDataSet")
        _sub(pa, "AncillaryData", name="channel_id").text = str(chan.id)
    containers = _sub(tm, "ContainerSet")
    hk = _sub(containers, "SequenceContainer", name="PUS_TM_3_25_Housekeeping")
    hk.set("shortDescription", "structure id (u16) then (channel id u16, typed value)*")
    _sub(hk, "EntryList")

    cm = _sub(root, "CommandMetaData")
    atypes, cmds = _sub(cm, "ArgumentTypeSet"), _sub(cm, "MetaCommandSet")
    opcode_type = _sub(
        atypes, "IntegerArgumentType", name="Opcode_Type", signed="false", sizeInBits="32"
    )
    _units(opcode_type, "")
    _encoding(opcode_type, "u32")
    for command in dictionary.commands.values():
        mc = _sub(cmds, "MetaCommand", name=_name(command.name))
        if command.description:
            mc.set("shortDescription", command.description[:80])
        ma = _sub(mc, "AncillaryDataSet")
        _sub(ma, "AncillaryData", name="opcode").text = str(command.opcode)
        _sub(ma, "AncillaryData", name="pus_service").text = "8,1"
        _sub(ma, "AncillaryData", name="critical").text = str(command.critical).lower()
        arg_list = _sub(mc, "ArgumentList")
        refs = []
        for arg in command.args:
            ref = _argument_type(atypes, command.name, arg)
            a = _sub(arg_list, "Argument", name=_name(arg.name), argumentTypeRef=ref)
            if arg.default is not None and not arg.required:
                a.set("initialValue", str(arg.default))
            refs.append(_name(arg.name))
        container = _sub(mc, "CommandContainer", name=f"{_name(command.name)}_Container")
        entries = _sub(container, "EntryList")
        fixed = _sub(entries, "FixedValueEntry", name="opcode", sizeInBits="32")
        fixed.set("binaryValue", f"{command.opcode:08X}")
        for ref in refs:
            _sub(entries, "ArgumentRefEntry", argumentRef=ref)
    ET.indent(root)
    return ET.ElementTree(root)


def write_xtce(dictionary: Dictionary, path: str | Path, system: str = "Bolas") -> Path:
    p = Path(path)
    to_xtce(dictionary, system).write(p, encoding="UTF-8", xml_declaration=True)
    return p
