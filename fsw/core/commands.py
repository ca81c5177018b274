"""Commands: opcode, a pydantic argument model with ranges and units, a handler.

A component declares a command by decorating a method::

    class Modes(Component):
        @command(1, SetModeArgs)
        def set_mode(self, args: SetModeArgs) -> str | None: ...

The argument model subclasses :class:`CommandArgs` and declares each argument with
:func:`Arg` (range and units). Validation failures become one message per argument
naming the argument, the value and the expected range, e.g.::

    modes.SET_MODE: argument 'dwell_s' = 7.5 is out of range [0, 5] s

Verification follows PUS service 1: a command is *accepted* (known opcode, valid
arguments), *started* (handler called), then *completed* or *failed*. A command that is
not accepted fails at acceptance and its handler never runs.
"""

from __future__ import annotations

import enum
import typing
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Literal

import annotated_types
from pydantic import BaseModel, ConfigDict, Field, ValidationError


class CommandArgs(BaseModel):
    """Base of every command argument model: unknown arguments and NaN/inf are rejected."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class NoArgs(CommandArgs):
    """A command without arguments."""


def Arg(
    default: Any = ...,
    *,
    ge: float | None = None,
    le: float | None = None,
    gt: float | None = None,
    lt: float | None = None,
    units: str = "",
    description: str = "",
) -> Any:
    """A command argument with an optional range and SI units (a pydantic ``Field``)."""
    return Field(
        default=default,
        ge=ge,
        le=le,
        gt=gt,
        lt=lt,
        description=description,
        json_schema_extra={"units": units},
    )


class Verification(enum.StrEnum):
    """Verification stages of one command (PUS service 1)."""

    ACCEPTED = "accepted"
    STARTED = "started"
    COMPLETED = "completed"
    FAILED = "failed"


@dataclass(frozen=True, slots=True)
class CommandResponse:
    """Outcome of one command.

    ``status`` is the final stage (COMPLETED or FAILED); ``stages`` every stage reached in
    order; ``failed_at`` is "acceptance" or "execution" for a failed command, else None.
    """

    opcode: int
    name: str
    status: Verification
    stages: tuple[Verification, ...]
    message: str = ""
    failed_at: str | None = None

    @property
    def ok(self) -> bool:
        return self.status is Verification.COMPLETED


@dataclass(frozen=True, slots=True)
class AutonomyRule:
    """An on-board rule allowed to run critical (irreversible) ``commands`` of its
    component without the operator's arm; ``enable_command`` (itself critical) switches
    it on or off; ``description`` says when it fires. Declared in a component's
    ``AUTONOMY`` table and exported in the dictionary; the dispatcher runs the commands
    under the rule only while the component's ``autonomy_enabled(rule)`` is true."""

    commands: tuple[str, ...]
    enable_command: str
    description: str


class CommandError(Exception):
    """Raised by a handler to fail a command with an operator-readable message."""


@dataclass(frozen=True, slots=True)
class CommandSpec:
    """Declaration of one command: local opcode (1..255), argument model, description.

    ``critical``: the uplink executes it only after an authenticated arm, within a window
    (two-step commanding, e.g. inflating the drag device); ``irreversible``: its effect
    cannot be undone by another command (inflating, releasing a latched gripper, changing
    the link key) — such a command must be critical. The dictionary exports both flags.
    """

    local_id: int
    args: type[CommandArgs]
    description: str = ""
    critical: bool = False
    name: str = field(default="", compare=False)
    method: str = field(default="", compare=False)
    irreversible: bool = False

    def __post_init__(self) -> None:
        if not 1 <= self.local_id <= 255:
            raise ValueError(f"command local_id = {self.local_id!r}: expected 1..255")
        if self.irreversible and not self.critical:
            raise ValueError(
                f"command {self.name or self.local_id}: irreversible, so it must be critical"
            )
        if not (isinstance(self.args, type) and issubclass(self.args, CommandArgs)):
            raise TypeError(f"command args {self.args!r}: expected a CommandArgs subclass")


def command(
    local_id: int,
    args: type[CommandArgs] = NoArgs,
    description: str = "",
    *,
    critical: bool = False,
    irreversible: bool = False,
) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Declare a component method as a command handler ``handler(self, args) -> str | None``.

    The command's name is the method name in upper case; the returned string (if any) is
    the completion message. ``critical=True`` marks a two-step (arm, then execute) command;
    ``irreversible=True`` (only with ``critical``) one whose effect cannot be undone.
    """

    def decorate(fn: Callable[..., Any]) -> Callable[..., Any]:
        doc = description or (fn.__doc__ or "").strip().split("\n")[0]
        fn.__command_spec__ = CommandSpec(  # type: ignore[attr-defined]
            local_id,
            args,
            doc,
            critical,
            name=fn.__name__.upper(),
            method=fn.__name__,
            irreversible=irreversible,
        )
        return fn

    return decorate


# --------------------------------------------------------------------------- arguments


def _bounds(info: Any) -> tuple[Any, Any, bool, bool]:
    """(low, high, low_exclusive, high_exclusive) of a pydantic FieldInfo."""
    low: Any = None
    high: Any = None
    low_x = high_x = False
    for m in info.metadata:
        if isinstance(m, annotated_types.Ge):
            low = m.ge
        elif isinstance(m, annotated_types.Gt):
            low, low_x = m.gt, True
        elif isinstance(m, annotated_types.Le):
            high = m.le
        elif isinstance(m, annotated_types.Lt):
            high, high_x = m.lt, True
        elif isinstance(m, annotated_types.Interval):
            if m.ge is not None:
                low = m.ge
            if m.gt is not None:
                low, low_x = m.gt, True
            if m.le is not None:
                high = m.le
            if m.lt is not None:
                high, high_x = m.lt, True
    return low, high, low_x, high_x


def range_text(low: Any, high: Any, low_x: bool = False, high_x: bool = False) -> str:
    """``[0, 5]``, ``(0, inf)``: the interval a value must lie in."""
    lo = "-inf" if low is None else f"{low:g}" if isinstance(low, float) else str(low)
    hi = "inf" if high is None else f"{high:g}" if isinstance(high, float) else str(high)
    return (
        f"{'(' if low_x or low is None else '['}{lo}, {hi}{')' if high_x or high is None else ']'}"
    )


def _type_info(annotation: Any) -> tuple[str, list[Any] | None]:
    """(type name, allowed values or None) of an argument annotation."""
    if isinstance(annotation, type) and issubclass(annotation, enum.Enum):
        return "enum", [m.name if not isinstance(m.value, str) else m.value for m in annotation]
    if typing.get_origin(annotation) is Literal:
        return "enum", list(typing.get_args(annotation))
    names = {bool: "bool", int: "i64", float: "f64", str: "str"}
    if annotation in names:
        return names[annotation], None
    return getattr(annotation, "__name__", str(annotation)), None


def arg_table(model: type[BaseModel]) -> list[dict[str, Any]]:
    """Each argument of ``model``: name, type, units, min, max, default, description."""
    rows = []
    for name, info in model.model_fields.items():
        low, high, low_x, high_x = _bounds(info)
        type_name, values = _type_info(info.annotation)
        extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
        row: dict[str, Any] = {
            "name": name,
            "type": type_name,
            "units": extra.get("units", ""),
            "min": low,
            "max": high,
            "min_exclusive": low_x,
            "max_exclusive": high_x,
            "required": info.is_required(),
            "default": None if info.is_required() else _plain(info.default),
            "description": info.description or "",
        }
        if values is not None:
            row["values"] = values
        rows.append(row)
    return rows


def _plain(value: Any) -> Any:
    if isinstance(value, Enum):
        return value.value
    return value


_RANGE_ERRORS = {"greater_than", "greater_than_equal", "less_than", "less_than_equal"}


def describe_validation_error(
    where: str, model: type[BaseModel], error: ValidationError, given: Any
) -> str:
    """One line per failing argument: name, value given, and the expected range or type."""
    fields = model.model_fields
    lines = []
    for e in error.errors(include_url=False):
        loc = ".".join(str(p) for p in e["loc"]) or "(arguments)"
        arg = str(e["loc"][0]) if e["loc"] else ""
        info = fields.get(arg)
        units = ""
        if info is not None and isinstance(info.json_schema_extra, dict):
            units = str(info.json_schema_extra.get("units", ""))
        value = given.get(arg, e.get("input")) if isinstance(given, dict) else e.get("input")
        kind = e["type"]
        if kind == "missing":
            expected = _expected(info, units) if info is not None else ""
            lines.append(f"{where}: argument '{loc}' is missing (expected {expected})")
        elif kind == "extra_forbidden":
            known = ", ".join(fields) or "none"
            lines.append(f"{where}: unknown argument '{loc}' = {value!r} (arguments: {known})")
        elif kind in _RANGE_ERRORS and info is not None:
            low, high, low_x, high_x = _bounds(info)
            rng = range_text(low, high, low_x, high_x)
            lines.append(
                f"{where}: argument '{loc}' = {value!r} is out of range {rng}"
                + (f" {units}" if units else "")
            )
        else:
            expected = _expected(info, units) if info is not None else ""
            lines.append(
                f"{where}: argument '{loc}' = {value!r}: {e['msg']}"
                + (f" (expected {expected})" if expected else "")
            )
    return "; ".join(lines)


def _expected(info: Any, units: str) -> str:
    type_name, values = _type_info(info.annotation)
    if values is not None:
        return "one of " + ", ".join(str(v) for v in values)
    low, high, low_x, high_x = _bounds(info)
    text = type_name
    if low is not None or high is not None:
        text += " in " + range_text(low, high, low_x, high_x)
    return text + (f" {units}" if units else "")


def validate_args(where: str, model: type[CommandArgs], args: Any) -> CommandArgs:
    """``args`` (mapping, model instance or None) as a validated ``model``.

    Raises:
        ValueError: naming every bad argument, its value and the expected range.
    """
    if isinstance(args, model):
        return args
    if args is None:
        args = {}
    if isinstance(args, BaseModel):
        args = args.model_dump()
    if not isinstance(args, dict):
        raise ValueError(f"{where}: arguments = {args!r}: expected a mapping of name -> value")
    try:
        return model.model_validate(args)
    except ValidationError as error:
        raise ValueError(describe_validation_error(where, model, error, args)) from None
