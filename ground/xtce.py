"""The flight dictionary as XTCE, generated with ``yamcs-pymdb`` (the Yamcs project's own).

Layout (space systems; names valid in XTCE, no dots)::

    /Bolas                       CCSDS primary header (pymdb's ``add_ccsds_header``), the
                                 abstract PUS-C TM header, TM[3,25] / TM[5,x] / TM[1,x]
                                 headers, the abstract TC[8,1] and TC[8,200] commands
    /Bolas/m<k>                  module k (APID k): its PUS-1 report containers, beacon
    /Bolas/m<k>/<component>      its telemetry channels (one parameter each, named as the
                                 channel's attribute, in its one wire type) and ``HK``,
                                 the component's PUS-3 structure
    /Bolas/m<k>/<component>/events   one container per event (restricted on its id) and
                                 its parameters ``<EVENT>__<field>``
    commands                     ``/Bolas/m<k>/<component>/<COMMAND>``

Restriction criteria: every container of module k is restricted on APID = k; HK on
service 3, subtype 25 and SID = component id; events on service 5 and event id; PUS-1
reports on service 1 and subtype; beacons on APID 0x400 + k (``drivers.ccsds.beacon``).
A structure's validity mask is ``HK_VALID`` (bit i: its i-th parameter holds a value).

Commands encode exactly what the Bolas ground parses (``drivers.ccsds.pus``): the PUS-C
TC header (version 2, ack flags 0b1111, service 8, subtype 1, source id 0), the opcode
(u32), then per argument its type code (``drivers.ccsds.values``, a fixed byte) and value.
Enumerated arguments go as their label (a string), the ``bool | int | float`` union as
``f64``. Ranges are the dictionary's; units too. Critical commands have significance
CRITICAL (ISO 14950 level B) with a warning that they need the two-step arm. Verifiers:
accepted on the module's TM[1,1], completed on TM[1,7], failed on its TM[1,2], [1,4] or
[1,8] (``failure_report``; the reason text is the verifier's return value). They match
the module's reports by stage, not by request id: the Bolas ground station (which
builds, numbers and signs every TC) sends one command per module at a time.
The PUS packet error control (CRC) and the authentication stay with the Bolas ground
station, which re-builds and signs what Yamcs sends it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from yamcs.pymdb import (
    AcceptedVerifier,
    ArgumentEntry,
    BooleanArgument,
    BooleanParameter,
    Charset,
    Command,
    CommandLevel,
    CompleteVerifier,
    Container,
    ContainerCheck,
    FailedVerifier,
    FixedValueEntry,
    FloatArgument,
    FloatEncoding,
    FloatParameter,
    IntegerArgument,
    IntegerEncoding,
    IntegerEncodingScheme,
    IntegerParameter,
    ParameterEntry,
    StringArgument,
    StringEncoding,
    StringParameter,
    Subsystem,
    System,
    all_of,
    any_of,
    eq,
)
from yamcs.pymdb.ccsds import add_ccsds_header

from drivers.ccsds.beacon import beacon_apid
from drivers.ccsds.values import TYPES
from ground.dictionary import ArgDef, ChannelDef, Dictionary, EventDef

XTCE_NS = "http://www.omg.org/spec/XTCE/20180204"
VERIFY_TIMEOUT_S = 60.0
_UTF8 = StringEncoding(length_bits=16, charset=Charset.UTF_8, termination=None)


def _u(bits: int) -> IntegerEncoding:
    return IntegerEncoding(bits=bits, scheme=IntegerEncodingScheme.UNSIGNED)


def _s(bits: int) -> IntegerEncoding:
    return IntegerEncoding(bits=bits, scheme=IntegerEncodingScheme.TWOS_COMPLEMENT)


def xtce_name(text: str) -> str:
    """A name XTCE and Yamcs accept as one path element: letters, digits, '_' and '-'
    (a '.' would split aggregate members in Yamcs)."""
    out = "".join(c if c.isalnum() or c in "_-" else "_" for c in text)
    return out or "_"


def _leaf(name: str) -> str:
    return xtce_name(name.split(".", 1)[1] if "." in name else name)


def _parameter(system: System, name: str, wire: str, units: str, description: str) -> Any:
    """One parameter in wire type ``wire`` (``drivers.ccsds.values`` names)."""
    kw: dict[str, Any] = {"short_description": description or None, "units": units or None}
    if wire in ("f32", "f64"):
        fbits: Literal[32, 64] = 32 if wire == "f32" else 64
        return FloatParameter(system, name, bits=fbits, encoding=FloatEncoding(fbits), **kw)
    if wire == "bool":
        return BooleanParameter(system, name, encoding=_u(8), **kw)
    if wire[0] in "ui" and wire[1:].isdigit():
        bits, signed = int(wire[1:]), wire[0] == "i"
        enc = _s(bits) if signed else _u(bits)
        return IntegerParameter(system, name, signed=signed, bits=bits, encoding=enc, **kw)
    return StringParameter(system, name, encoding=_UTF8, **kw)


class _Builder:
    """Builds the space-system tree of :func:`to_xtce`."""

    def __init__(self, dictionary: Dictionary, system: str, modules: int) -> None:
        self.d = dictionary
        self.modules = modules
        self.root = System(xtce_name(system))
        self.hdr = add_ccsds_header(self.root)
        self._pus_headers()

    # ---------------------------------------------------------------- shared headers
    def _pus_headers(self) -> None:
        r = self.root
        self.service = IntegerParameter(r, "pus_service", signed=False, bits=8, encoding=_u(8))
        self.subtype = IntegerParameter(r, "pus_subtype", signed=False, bits=8, encoding=_u(8))
        head = [
            IntegerParameter(r, "pus_version", signed=False, bits=4, encoding=_u(4)),
            IntegerParameter(r, "pus_time_ref", signed=False, bits=4, encoding=_u(4)),
            self.service,
            self.subtype,
            IntegerParameter(r, "pus_msg_counter", signed=False, bits=16, encoding=_u(16)),
            IntegerParameter(r, "pus_dest_id", signed=False, bits=16, encoding=_u(16)),
            IntegerParameter(r, "cds_pfield", signed=False, bits=8, encoding=_u(8)),
            IntegerParameter(r, "cds_day", signed=False, bits=16, encoding=_u(16)),
            IntegerParameter(r, "cds_ms_of_day", signed=False, bits=32, encoding=_u(32)),
        ]
        self.pus_tm = Container(
            r,
            "pus_tm",
            [ParameterEntry(p) for p in head],
            base=self.hdr.tm_container,
            abstract=True,
            condition=eq(self.hdr.tm_secondary_header, "Present"),
            short_description="PUS-C TM secondary header (14 B, CDS short time)",
        )
        self.sid = IntegerParameter(r, "HK_SID", signed=False, bits=16, encoding=_u(16))
        self.valid = IntegerParameter(r, "HK_VALID", signed=False, bits=64, encoding=_u(64))
        self.hk = Container(
            r,
            "pus3_hk",
            [ParameterEntry(self.sid), ParameterEntry(self.valid)],
            base=self.pus_tm,
            abstract=True,
            condition=all_of(eq(self.service, 3), eq(self.subtype, 25)),
        )
        self.event_id = IntegerParameter(r, "EVENT_ID", signed=False, bits=16, encoding=_u(16))
        self.event = Container(
            r, "pus5_event", [ParameterEntry(self.event_id)], base=self.pus_tm, abstract=True,
            condition=eq(self.service, 5),
        )  # fmt: skip
        self.request = IntegerParameter(
            r, "PUS1_REQUEST_ID", signed=False, bits=32, encoding=_u(32)
        )
        self.sec_seq = IntegerParameter(r, "PUS1_SEQUENCE", signed=False, bits=64, encoding=_u(64))
        self.pus1 = Container(
            r, "pus1_report", [ParameterEntry(self.request), ParameterEntry(self.sec_seq)],
            base=self.pus_tm, abstract=True, condition=eq(self.service, 1),
        )  # fmt: skip
        self.fail_code = IntegerParameter(
            r, "PUS1_FAILURE_CODE", signed=False, bits=16, encoding=_u(16)
        )
        self.fail_type = IntegerParameter(
            r, "PUS1_FAILURE_TYPE", signed=False, bits=8, encoding=_u(8)
        )
        self.fail_text = StringParameter(r, "PUS1_FAILURE_TEXT", encoding=_UTF8)
        self.beacon_text = StringParameter(
            r, "BEACON_TEXT", encoding=StringEncoding(length_bits=8, termination=None)
        )

    # ---------------------------------------------------------------- per module
    def module(self, m: int) -> None:
        msys = Subsystem(self.root, f"m{m}", short_description=f"module {m} (APID {m})")
        apid = eq(self.hdr.tm_apid, m)
        reports = {}
        for name, subtype in (
            ("acceptance_success", 1), ("acceptance_failure", 2), ("start_success", 3),
            ("start_failure", 4), ("completion_success", 7), ("completion_failure", 8),
        ):  # fmt: skip
            reports[name] = Container(
                msys, name, [], base=self.pus1, condition=all_of(apid, eq(self.subtype, subtype)),
            )  # fmt: skip
        reports["failure"] = Container(
            msys, "failure_report",
            [ParameterEntry(p) for p in (self.fail_code, self.fail_type, self.fail_text)],
            base=self.pus1,
            condition=all_of(apid, any_of(eq(self.subtype, 2), eq(self.subtype, 4),
                                          eq(self.subtype, 8))),
            short_description="TM[1,2], [1,4] or [1,8]: failure code and reason",
        )  # fmt: skip
        Container(
            msys, "beacon", [ParameterEntry(self.beacon_text)], base=self.hdr.tm_container,
            condition=eq(self.hdr.tm_apid, beacon_apid(m)),
        )  # fmt: skip
        systems: dict[str, Subsystem] = {}

        def comp(name: str) -> Subsystem:
            if name not in systems:
                systems[name] = Subsystem(msys, xtce_name(name))
            return systems[name]

        for sdef in self.d.structures.values():
            csys = comp(sdef.component or sdef.parameters[0].split(".")[0])
            params = []
            for pname, wire in zip(sdef.parameters, sdef.types, strict=True):
                chan: ChannelDef = self.d.telemetry[pname]
                params.append(_parameter(csys, _leaf(pname), wire, chan.units, chan.description))
            Container(
                csys, "HK", [ParameterEntry(p) for p in params], base=self.hk,
                condition=all_of(apid, eq(self.sid, sdef.sid)),
                short_description=f"PUS-3 structure {sdef.sid}",
            )  # fmt: skip
        for ev in self.d.events.values():
            self._event(comp(ev.name.split(".")[0]), apid, ev)
        for cmd in self.d.commands.values():
            self._command(comp(cmd.name.split(".")[0]), m, cmd, reports)

    def _event(self, csys: Subsystem, apid: Any, ev: EventDef) -> None:
        esys = next((s for s in csys.subsystems if s.name == "events"), None)
        if esys is None:
            esys = Subsystem(csys, "events")
        leaf = _leaf(ev.name)
        fields = list(ev.fields or [])
        types = list(ev.arg_types or [])
        params = [
            _parameter(esys, f"{leaf}__{xtce_name(f)}", t, "", "")
            for f, t in zip(fields, types, strict=False)
        ]
        Container(
            esys, leaf, [ParameterEntry(p) for p in params], base=self.event,
            condition=all_of(apid, eq(self.event_id, ev.id)),
            short_description=f"{ev.severity}: {ev.format}"[:200],
        )  # fmt: skip

    def _command(self, csys: Subsystem, m: int, cmd: Any, reports: dict[str, Container]) -> None:
        entries: list[Any] = [
            FixedValueEntry("2F", name="pus_version_ack"),
            FixedValueEntry("08", name="pus_service"),
            FixedValueEntry("01", name="pus_subtype"),
            FixedValueEntry("0000", name="pus_source_id"),
            FixedValueEntry(f"{cmd.opcode:08x}", name="opcode"),
        ]
        arguments = []
        for arg in cmd.args:
            argument, wire = _argument(arg)
            arguments.append(argument)
            entries.append(FixedValueEntry(f"{TYPES[wire][0]:02x}", name=f"{argument.name}_type"))
            entries.append(ArgumentEntry(argument))
        command = Command(
            csys,
            _leaf(cmd.name),
            base=self.hdr.tc_command,
            assignments={"ccsds_apid": m, "ccsds_secondary_header": "Present"},
            arguments=arguments,
            entries=entries,
            short_description=(cmd.description or None),
            level=CommandLevel.CRITICAL if cmd.critical else CommandLevel.NORMAL,
            warning_message=(
                ("irreversible" if cmd.irreversible else "critical")
                + ": the ground station sends it only after the operator's two-step arm"
                if cmd.critical
                else None
            ),
            extra={
                "opcode": str(cmd.opcode),
                "critical": str(cmd.critical).lower(),
                "irreversible": str(cmd.irreversible).lower(),
            },
        )
        command.accepted_verifier = AcceptedVerifier(
            ContainerCheck(reports["acceptance_success"]), timeout=VERIFY_TIMEOUT_S
        )
        command.complete_verifiers.append(
            CompleteVerifier(
                ContainerCheck(reports["completion_success"]), timeout=VERIFY_TIMEOUT_S
            )
        )
        command.failed_verifier = FailedVerifier(
            ContainerCheck(reports["failure"]),
            timeout=VERIFY_TIMEOUT_S,
            return_parameter=self.fail_text,
        )


def _argument(arg: ArgDef) -> tuple[Any, str]:
    """(pymdb argument, wire type) of a command argument."""
    kw: dict[str, Any] = {"short_description": arg.description or None, "units": arg.units or None}
    if not arg.required and arg.default is not None:
        kw["default"] = arg.default
    name = xtce_name(arg.name)
    wire = arg.wire_type()
    if arg.type == "enum":
        values = ", ".join(str(v) for v in arg.values or [])
        kw["short_description"] = f"one of: {values}"[:200]
        return StringArgument(name, encoding=_UTF8, **kw), "str"
    if "|" in arg.type:  # a union: sent as f64
        kw.pop("default", None)
        return FloatArgument(name, bits=64, encoding=FloatEncoding(64), **kw), "f64"
    if wire in ("f32", "f64"):
        fbits: Literal[32, 64] = 32 if wire == "f32" else 64
        return (
            FloatArgument(
                name, bits=fbits, encoding=FloatEncoding(fbits), minimum=arg.min, maximum=arg.max,
                minimum_inclusive=not arg.min_exclusive, maximum_inclusive=not arg.max_exclusive,
                **kw,
            ),
            wire,
        )  # fmt: skip
    if wire == "bool":
        return BooleanArgument(name, encoding=_u(8), **kw), wire
    if wire[0] in "ui" and wire[1:].isdigit():
        bits, signed = int(wire[1:]), wire[0] == "i"
        lo = None if arg.min is None else int(arg.min) + int(arg.min_exclusive)
        hi = None if arg.max is None else int(arg.max) - int(arg.max_exclusive)
        enc = _s(bits) if signed else _u(bits)
        return (
            IntegerArgument(
                name, signed=signed, bits=bits, minimum=lo, maximum=hi, encoding=enc, **kw
            ),
            wire,
        )
    return StringArgument(name, encoding=_UTF8, **kw), "str"


def to_xtce(dictionary: Dictionary, system: str = "Bolas", modules: int = 3) -> System:
    """The pymdb space-system tree of ``dictionary`` for modules 1..``modules``."""
    builder = _Builder(dictionary, system, modules)
    for m in range(1, modules + 1):
        builder.module(m)
    return builder.root


def write_xtce(
    dictionary: Dictionary, path: str | Path, system: str = "Bolas", modules: int = 3
) -> Path:
    """Write the XTCE XML of ``dictionary`` to ``path``."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w") as f:
        to_xtce(dictionary, system, modules).dump(f)
    return out


def mdb_names(dictionary: Dictionary, system: str = "Bolas", modules: int = 3) -> set[str]:
    """Qualified XTCE names every channel and command of ``dictionary`` gets, per module
    (``/Bolas/m1/power/BATTERY_V``): what an MDB built from it must hold."""
    out: set[str] = set()
    for m in range(1, modules + 1):
        for name in [*dictionary.telemetry, *dictionary.commands]:
            comp = xtce_name(name.split(".")[0])
            out.add(f"/{xtce_name(system)}/m{m}/{comp}/{_leaf(name)}")
    return out
