"""The flight dictionary as the ground reads it (exported by ``bolas fsw dictionary --json``).

The ground imports nothing of ``fsw``: it reads the exported JSON. The loader accepts
this minimal schema (every key beyond these is kept but ignored)::

    {
      "commands":   [{"name": "modes.SET_MODE", "opcode": 257, "critical": false,
                      "description": "...",
                      "args": [{"name": "mode", "type": "enum", "values": ["SAFE", ...],
                                "units": "", "min": null, "max": null,
                                "min_exclusive": false, "max_exclusive": false,
                                "required": true, "default": null}]}],
      "telemetry":  [{"name": "power.battery_v", "id": 513, "type": "f64", "units": "V",
                      "description": "...", "limits": {"red_low": 6.0, ...}}],
      "events":     [{"name": "sched.OVERRUN", "id": 300, "severity": "WARNING",
                      "format": "task {task} overran"}],
      "parameters": [{"name": "adcs.kp", "id": 700, "type": "f64", "default": 0.1,
                      "min": 0, "max": 1, "units": ""}]
    }

Also accepted, because the flight exporter may write them so: a ``"component"`` key
(the full name is then ``component.name``), ``"id"`` for a command's opcode, ``"ge"``/
``"le"`` for min/max, ``"channels"`` for ``"telemetry"``, sections given as objects keyed
by name, and the whole dictionary nested under a ``"dictionary"`` key. Types are the wire
types of :mod:`drivers.ccsds.values` (aliases allowed), plus ``enum`` (sent as its
string value) and, for telemetry, ``record`` (a JSON text sent as ``str``).

Event severities (F Prime / fsw names) map onto PUS service-5 subtypes:
DEBUG, INFO → 1 (info), WARNING → 2 (low), ERROR → 3 (medium), FATAL → 4 (high).
"""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from drivers.ccsds.values import canonical_type, int_range

EXTRA_TYPES = ("enum", "record")
SEVERITY_TO_PUS = {"DEBUG": 1, "INFO": 1, "WARNING": 2, "ERROR": 3, "FATAL": 4}
PUS_TO_SEVERITY = {1: "INFO", 2: "WARNING", 3: "ERROR", 4: "FATAL"}


def _type(value: Any) -> str:
    text = str(value).strip().lower()
    if "|" in text:  # a union such as "bool | int | float": any one of them, by value
        parts = [_type(part) for part in text.split("|")]
        if any(p in EXTRA_TYPES or "|" in p for p in parts):
            raise ValueError(f"type {value!r}: a union may hold only wire types")
        return "|".join(dict.fromkeys(parts))
    if text in EXTRA_TYPES:
        return text
    return canonical_type(text)


class _Model(BaseModel):
    model_config = ConfigDict(extra="ignore", frozen=True)


class ArgDef(_Model):
    """One command argument."""

    name: str = Field(min_length=1)
    type: str
    units: str = ""
    min: int | float | None = None  # int kept exact (a 64-bit bound is no float)
    max: int | float | None = None
    min_exclusive: bool = False
    max_exclusive: bool = False
    required: bool = True
    default: Any = None
    values: list[Any] | None = None
    description: str = ""

    _check_type = field_validator("type", mode="before")(lambda cls, v: _type(v))

    def wire_type(self) -> str:
        """The wire type (for a union: its first member; the value picks, see encode_args)."""
        if self.type == "enum":
            return "str"
        return self.type.split("|")[0]

    def alternatives(self) -> list[str]:
        return self.type.split("|")


class CommandDef(_Model):
    name: str = Field(min_length=1)
    opcode: int = Field(ge=0, lt=2**32)
    args: list[ArgDef] = []
    critical: bool = False
    #: its effect cannot be undone (the flight side makes every such command critical)
    irreversible: bool = False
    description: str = ""


class ChannelDef(_Model):
    name: str = Field(min_length=1)
    id: int = Field(ge=0, lt=2**16)
    type: str
    units: str = ""
    description: str = ""
    limits: dict[str, float | None] | None = None

    _check_type = field_validator("type", mode="before")(lambda cls, v: _type(v))


class EventDef(_Model):
    name: str = Field(min_length=1)
    id: int = Field(ge=0, lt=2**16)
    severity: str = "INFO"
    format: str = ""
    fields: list[str] | None = None
    #: wire type of each field, in order (PUS-5 parameters; ``fsw.core.housekeeping``)
    arg_types: list[str] | None = None
    description: str = ""

    @field_validator("arg_types", mode="before")
    @classmethod
    def _arg_types(cls, v: Any) -> Any:
        if v is None:
            return None
        if not isinstance(v, list):
            raise ValueError(f"arg_types {v!r} is not a list")
        return [canonical_type(t) for t in v]

    @field_validator("severity", mode="before")
    @classmethod
    def _severity(cls, v: Any) -> str:
        if isinstance(v, int) and not isinstance(v, bool):
            names = ["DEBUG", "INFO", "WARNING", "ERROR", "FATAL"]
            if not 0 <= v < len(names):
                raise ValueError(f"severity {v} is not 0..4")
            return names[v]
        text = str(v).upper()
        if text not in SEVERITY_TO_PUS:
            raise ValueError(f"severity {v!r} is not one of {sorted(SEVERITY_TO_PUS)}")
        return text


class ParameterDef(_Model):
    name: str = Field(min_length=1)
    id: int = Field(ge=0, lt=2**16)
    type: str = "f64"
    default: Any = None
    min: int | float | None = None  # int kept exact (a 64-bit bound is no float)
    max: int | float | None = None
    units: str = ""
    description: str = ""

    _check_type = field_validator("type", mode="before")(lambda cls, v: _type(v))


class StructureDef(_Model):
    """A PUS-3 housekeeping structure: its SID and its parameters in order, with their
    wire types (one per channel)."""

    sid: int = Field(ge=0, lt=0xC0)
    component: str = ""
    parameters: list[str]
    types: list[str]

    _check_types = field_validator("types", mode="before")(
        lambda cls, v: [canonical_type(t) for t in v] if isinstance(v, list) else v
    )


def _wire_of(channel: ChannelDef) -> str:
    """The one wire type of a channel (a record goes as its JSON text)."""
    return "str" if channel.type == "record" else channel.type


def derive_structures(telemetry: Sequence[ChannelDef]) -> list[StructureDef]:
    """Structures as the flight builds them when a dictionary lists none: one per
    component (SID = id // 256), channels ordered by id."""
    by_sid: dict[int, list[ChannelDef]] = {}
    for chan in sorted(telemetry, key=lambda c: c.id):
        by_sid.setdefault(chan.id >> 8, []).append(chan)
    return [
        StructureDef(
            sid=sid,
            component=chans[0].name.split(".")[0],
            parameters=[c.name for c in chans],
            types=[_wire_of(c) for c in chans],
        )
        for sid, chans in sorted(by_sid.items())
        if sid < 0xC0
    ]


@dataclass(frozen=True, slots=True)
class Sample:
    """A decoded telemetry sample: channel name and units from the dictionary."""

    channel: str
    channel_id: int
    value: Any
    units: str
    known: bool


def _section(raw: Mapping[str, Any], *names: str) -> list[dict[str, Any]]:
    for name in names:
        if name in raw and raw[name] is not None:
            section = raw[name]
            if isinstance(section, Mapping):
                if not all(isinstance(v, Mapping) for v in section.values()):
                    raise ValueError(f"dictionary section {name!r}: entries must be objects")
                return [
                    {"name": str(k), **{str(a): b for a, b in v.items()}}
                    for k, v in section.items()
                ]
            if not isinstance(section, list):
                raise ValueError(f"dictionary section {name!r} is {type(section).__name__}")
            bad = [i for i, item in enumerate(section) if not isinstance(item, Mapping)]
            if bad:
                raise ValueError(f"dictionary section {name!r}: entry {bad[0]} is not an object")
            return [{str(k): v for k, v in item.items()} for item in section]
    return []


def _full_name(entry: dict[str, Any]) -> dict[str, Any]:
    component = entry.get("component")
    name = str(entry.get("name", ""))
    if component and "." not in name:
        entry["name"] = f"{component}.{name}"
    return entry


def _command_entry(entry: dict[str, Any]) -> dict[str, Any]:
    entry = _full_name(entry)
    if "opcode" not in entry and "id" in entry:
        entry["opcode"] = entry["id"]
    args = entry.get("args") or entry.get("arguments") or []
    if not isinstance(args, list) or not all(isinstance(a, Mapping) for a in args):
        raise ValueError(f"command {entry.get('name')!r}: args must be a list of objects")
    fixed = []
    for arg in args:
        arg = {str(k): v for k, v in arg.items()}
        arg.setdefault("min", arg.get("ge", arg.get("gt")))
        arg.setdefault("max", arg.get("le", arg.get("lt")))
        if "gt" in arg:
            arg.setdefault("min_exclusive", True)
        if "lt" in arg:
            arg.setdefault("max_exclusive", True)
        fixed.append(arg)
    entry["args"] = fixed
    return entry


def _param_entry(entry: dict[str, Any]) -> dict[str, Any]:
    entry = _full_name(entry)
    entry.setdefault("min", entry.get("ge"))
    entry.setdefault("max", entry.get("le"))
    return entry


class Dictionary:
    """Commands, telemetry channels, events and parameters by name and by id."""

    def __init__(
        self,
        commands: Sequence[CommandDef],
        telemetry: Sequence[ChannelDef],
        events: Sequence[EventDef] = (),
        parameters: Sequence[ParameterDef] = (),
        source: str = "",
        structures: Sequence[StructureDef] | None = None,
    ) -> None:
        self.commands = {c.name: c for c in commands}
        self.telemetry = {c.name: c for c in telemetry}
        self.events = {e.name: e for e in events}
        self.parameters = {p.name: p for p in parameters}
        self.source = source
        self._channel_by_id = {c.id: c for c in telemetry}
        #: (channel id, wire type) -> (name, units, record), see ``sample_meta``
        self._sample_meta: dict[tuple[int, str], tuple[str, str, bool]] = {}
        self._event_by_id = {e.id: e for e in events}
        self._command_by_opcode = {c.opcode: c for c in commands}
        for what, items, key in (
            ("command opcode", commands, "opcode"),
            ("telemetry id", telemetry, "id"),
            ("event id", events, "id"),
            ("command name", commands, "name"),
            ("telemetry name", telemetry, "name"),
        ):
            seen: dict[Any, str] = {}
            for item in items:
                k = getattr(item, key)
                if k in seen:
                    raise ValueError(f"dictionary: duplicate {what} {k!r} ({seen[k]}, {item.name})")
                seen[k] = item.name
        self.structures = {
            s.sid: s for s in (derive_structures(telemetry) if structures is None else structures)
        }
        self._check_structures(source)

    def _check_structures(self, source: str) -> None:
        """Every structure parameter is a channel, sent in the channel's one wire type."""
        for sdef in self.structures.values():
            if len(sdef.parameters) != len(sdef.types):
                raise ValueError(
                    f"dictionary {source}: structure {sdef.sid}: {len(sdef.parameters)} "
                    f"parameters but {len(sdef.types)} types"
                )
            for name, wire in zip(sdef.parameters, sdef.types, strict=True):
                chan = self.telemetry.get(name)
                if chan is None:
                    raise ValueError(
                        f"dictionary {source}: structure {sdef.sid} names {name!r}, "
                        "which is no telemetry channel"
                    )
                if _wire_of(chan) != wire:
                    raise ValueError(
                        f"dictionary {source}: structure {sdef.sid} sends {name} as {wire}, "
                        f"declared {chan.type}"
                    )

    def structure(self, sid: int) -> StructureDef | None:
        """The housekeeping structure with id ``sid`` (None if not declared)."""
        return self.structures.get(sid)

    # ------------------------------------------------------------ loading
    @classmethod
    def from_data(cls, raw: Mapping[str, Any], source: str = "") -> Dictionary:
        if not isinstance(raw, Mapping):
            raise ValueError(f"dictionary {source or ''}: expected a JSON object")
        if "dictionary" in raw and isinstance(raw["dictionary"], Mapping):
            raw = raw["dictionary"]
        built: dict[str, list[Any]] = {}
        for key, names, model, fix in (
            ("commands", ("commands",), CommandDef, _command_entry),
            ("telemetry", ("telemetry", "channels"), ChannelDef, _full_name),
            ("events", ("events",), EventDef, _full_name),
            ("parameters", ("parameters",), ParameterDef, _param_entry),
        ):
            items = []
            for i, entry in enumerate(_section(raw, *names)):
                try:
                    items.append(model.model_validate(fix(entry)))
                except ValidationError as error:
                    first = error.errors()[0]
                    loc = ".".join(str(x) for x in first["loc"])
                    raise ValueError(
                        f"dictionary {source}: {key}[{i}] ({entry.get('name', '?')!r}) "
                        f"{loc}: {first['msg']}"
                    ) from None
            built[key] = items
        structures = None
        if raw.get("housekeeping") is not None:
            structures = []
            for i, entry in enumerate(_section(raw, "housekeeping")):
                try:
                    structures.append(StructureDef.model_validate(entry))
                except ValidationError as error:
                    first = error.errors()[0]
                    loc = ".".join(str(x) for x in first["loc"])
                    raise ValueError(
                        f"dictionary {source}: housekeeping[{i}] {loc}: {first['msg']}"
                    ) from None
        return cls(
            built["commands"],
            built["telemetry"],
            built["events"],
            built["parameters"],
            source,
            structures,
        )

    @classmethod
    def load(cls, path: str | Path) -> Dictionary:
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"dictionary file {str(p)!r} does not exist")
        try:
            raw = json.loads(p.read_text())
        except json.JSONDecodeError as error:
            raise ValueError(f"dictionary file {str(p)!r} is not JSON: {error}") from None
        return cls.from_data(raw, str(p))

    # ------------------------------------------------------------ commands
    def command(self, name: str) -> CommandDef:
        if name in self.commands:
            return self.commands[name]
        folded = [c for c in self.commands if c.lower() == name.lower()]
        if len(folded) == 1:
            return self.commands[folded[0]]
        close = sorted(c for c in self.commands if name.lower().split(".")[-1] in c.lower())
        hint = f"; did you mean {close[:5]}" if close else ""
        raise ValueError(f"command {name!r} is not in the dictionary{hint}")

    def command_by_opcode(self, opcode: int) -> CommandDef | None:
        return self._command_by_opcode.get(opcode)

    def encode_args(
        self, name: str, args: Mapping[str, Any] | Sequence[str] = ()
    ) -> tuple[CommandDef, list[tuple[str, Any]]]:
        """Validate ``args`` for command ``name``; return it and its wire (type, value) list.

        ``args`` is a mapping name → value, or CLI strings ``"name=value"`` / positional
        values in declaration order. Errors name the command, the argument, the value and
        what was expected; nothing is sent on error.
        """
        cmd = self.command(name)
        given = _args_mapping(cmd, args)
        unknown = sorted(set(given) - {a.name for a in cmd.args})
        if unknown:
            expected = [a.name for a in cmd.args]
            raise ValueError(f"{cmd.name}: unknown argument(s) {unknown}; expected {expected}")
        out = []
        for arg in cmd.args:
            if arg.name in given:
                out.append(_coerce_any(cmd.name, arg, given[arg.name]))
            elif not arg.required:
                out.append(_coerce_any(cmd.name, arg, arg.default))
            else:
                raise ValueError(f"{cmd.name}: argument {arg.name!r} is required")
        return cmd, out

    # ------------------------------------------------------------ telemetry
    def channel(self, name: str) -> ChannelDef:
        if name not in self.telemetry:
            raise ValueError(f"telemetry channel {name!r} is not in the dictionary")
        return self.telemetry[name]

    def channel_by_id(self, channel_id: int) -> ChannelDef | None:
        return self._channel_by_id.get(channel_id)

    def decode_sample(self, channel_id: int, wire_type: str, value: Any) -> Sample:
        """Name and units for one HK sample; a type that contradicts the dictionary raises."""
        chan = self._channel_by_id.get(channel_id)
        if chan is None:
            return Sample(f"unknown.{channel_id}", channel_id, value, "", False)
        if not _compatible(chan.type, wire_type):
            raise ValueError(
                f"channel {chan.name} (id {channel_id}) is {chan.type}, received {wire_type}"
            )
        if chan.type == "record" and isinstance(value, str):
            with contextlib.suppress(json.JSONDecodeError):
                value = json.loads(value)
        return Sample(chan.name, channel_id, value, chan.units, True)

    def sample_meta(self, channel_id: int, wire_type: str) -> tuple[str, str, bool]:
        """(channel name, units, record) that :meth:`decode_sample` gives a sample of
        ``channel_id`` on the wire as ``wire_type``: ``record`` says a ``str`` value is
        JSON text to load. Memoised per (id, wire type); a contradicting type raises
        ``decode_sample``'s ``ValueError`` every time (never memoised)."""
        key = (channel_id, wire_type)
        meta = self._sample_meta.get(key)
        if meta is None:
            chan = self._channel_by_id.get(channel_id)
            if chan is None:
                meta = (f"unknown.{channel_id}", "", False)
            else:
                if not _compatible(chan.type, wire_type):
                    raise ValueError(
                        f"channel {chan.name} (id {channel_id}) is {chan.type}, received "
                        f"{wire_type}"
                    )
                meta = (chan.name, chan.units, chan.type == "record")
            self._sample_meta[key] = meta
        return meta

    def event_by_id(self, event_id: int) -> EventDef | None:
        return self._event_by_id.get(event_id)

    def event_text(self, event_id: int, args: Sequence[Any]) -> tuple[str, str, str]:
        """(name, severity, text) of an event report, formatted with its arguments."""
        ev = self._event_by_id.get(event_id)
        if ev is None:
            return f"unknown.{event_id}", "", f"event {event_id} args {list(args)}"
        import string

        fields: list[str] = list(ev.fields or [])
        if not fields:
            try:
                parsed = list(string.Formatter().parse(ev.format))
            except ValueError:
                parsed = []
            for _, field_name, _, _ in parsed:
                if field_name:
                    root = field_name.split(".")[0].split("[")[0]
                    if root not in fields:
                        fields.append(root)
        fmt = ev.format.replace("!r}", "}") if ev.arg_types is not None else ev.format
        try:
            text = fmt.format(**dict(zip(fields, args, strict=False)))
        except (KeyError, IndexError, ValueError, TypeError, AttributeError):
            text = f"{ev.format} {list(args)}"
        return ev.name, ev.severity, text

    def summary(self) -> dict[str, int]:
        return {
            "commands": len(self.commands),
            "telemetry": len(self.telemetry),
            "events": len(self.events),
            "parameters": len(self.parameters),
        }


def _compatible(declared: str, wire: str) -> bool:
    if declared == wire:
        return True
    if declared == "record":
        return wire in ("str", "bytes")
    ints = {"u8", "u16", "u32", "u64", "i8", "i16", "i32", "i64"}
    if declared in ints:
        return wire in ints
    if declared in ("f32", "f64"):
        return wire in ("f32", "f64") or wire in ints
    return False


def _args_mapping(cmd: CommandDef, args: Mapping[str, Any] | Sequence[str]) -> dict[str, Any]:
    if isinstance(args, Mapping):
        return dict(args)
    given: dict[str, Any] = {}
    positional = 0
    for item in args:
        text = str(item)
        if "=" in text:
            key, value = text.split("=", 1)
            given[key.strip()] = value
        else:
            if positional >= len(cmd.args):
                raise ValueError(
                    f"{cmd.name}: too many arguments ({positional + 1}); expected "
                    f"{[a.name for a in cmd.args]}"
                )
            given[cmd.args[positional].name] = text
            positional += 1
    return given


def _coerce_any(command: str, arg: ArgDef, value: Any) -> tuple[str, Any]:
    """(wire type, value): for a union type, the first member the value fits, trying
    bool, then integers, then floats, then str (so "3" is an integer, "3.5" a float)."""
    alternatives = arg.alternatives()
    if len(alternatives) == 1:
        return arg.wire_type(), _coerce(command, arg, value)
    order = sorted(
        alternatives,
        key=lambda t: (t != "bool", t[0] != "u" and t[0] != "i", t not in ("f32", "f64")),
    )
    if isinstance(value, bool) and "bool" in alternatives:
        return "bool", value
    errors = []
    for t in order:
        if (
            t == "bool"
            and not isinstance(value, bool)
            and str(value).strip().lower() not in ("true", "false", "yes", "no", "on", "off")
        ):
            continue  # 0/1 are integers when the union has integers
        if t != "bool" and isinstance(value, bool):
            continue
        if t[0] in "ui" and isinstance(value, float):
            continue  # a Python float stays a float
        if (
            t in ("f32", "f64")
            and isinstance(value, int)
            and not isinstance(value, bool)
            and any(a[0] in "ui" for a in alternatives)
        ):
            continue
        try:
            return t, _coerce(command, arg.model_copy(update={"type": t}), value)
        except ValueError as error:
            errors.append(str(error))
    raise ValueError(
        f"{command}: argument {arg.name!r} = {value!r}: expected one of {' | '.join(alternatives)}"
    )


def _coerce(command: str, arg: ArgDef, value: Any) -> Any:
    where = f"{command}: argument {arg.name!r} = {value!r}"
    t = arg.type
    if value is None:
        raise ValueError(f"{where}: a value is required")
    if t == "enum":
        allowed = [str(v) for v in (arg.values or [])]
        if str(value) not in allowed:
            raise ValueError(f"{where}: expected one of {allowed}")
        return str(value)
    if t == "bool":
        if isinstance(value, bool):
            return value
        text = str(value).strip().lower()
        if text in ("1", "true", "yes", "on"):
            return True
        if text in ("0", "false", "no", "off"):
            return False
        raise ValueError(f"{where}: expected a bool (true/false)")
    if t in ("str", "record"):
        return str(value)
    if t == "bytes":
        try:
            return bytes.fromhex(str(value)) if isinstance(value, str) else bytes(value)
        except ValueError:
            raise ValueError(f"{where}: expected hex bytes") from None
    if t in ("f32", "f64"):
        try:
            number: float | int = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{where}: expected a number{_units(arg)}") from None
        if not math.isfinite(number):
            raise ValueError(f"{where}: expected a finite number{_units(arg)}")
    else:
        try:
            if isinstance(value, str):
                number = int(value, 0)
            elif isinstance(value, float) and value.is_integer():
                number = int(value)
            elif isinstance(value, int) and not isinstance(value, bool):
                number = value
            else:
                raise ValueError
        except ValueError:
            raise ValueError(f"{where}: expected an integer{_units(arg)}") from None
        lo_hi = int_range(t)
        assert lo_hi is not None
        if not lo_hi[0] <= number <= lo_hi[1]:
            raise ValueError(f"{where}: outside the {t} range [{lo_hi[0]}, {lo_hi[1]}]")
    low_bad = arg.min is not None and (number <= arg.min if arg.min_exclusive else number < arg.min)
    high_bad = arg.max is not None and (
        number >= arg.max if arg.max_exclusive else number > arg.max
    )
    if low_bad or high_bad:
        lo = "-inf" if arg.min is None else f"{arg.min:g}"
        hi = "inf" if arg.max is None else f"{arg.max:g}"
        interval = (
            f"{'(' if arg.min_exclusive or arg.min is None else '['}{lo}, "
            f"{hi}{')' if arg.max_exclusive or arg.max is None else ']'}"
        )
        raise ValueError(f"{where}: out of range {interval}{_units(arg)}")
    return number


def _units(arg: ArgDef) -> str:
    return f" {arg.units}" if arg.units else ""
