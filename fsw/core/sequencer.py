"""Stored command sequences with relative and absolute time tags (F Prime / cFS SC style).

A sequence is a list of time-tagged commands, given as data (:class:`SequenceModel`) or as
text, one command per line::

    # comment
    R 0      modes.SET_MODE mode=DEPLOYED     # R: seconds after the previous command
    R 2.5    cmd.NOOP
    A 120.0  modes.SET_MODE mode=SEPARATION   # A: absolute flight-clock time [s]

Argument values are JSON (``3``, ``2.5``, ``true``, ``"text"``) or bare words (strings).

A sequence is **validated entirely before it can run**: every command must exist and its
arguments must pass the command's argument model; relative delays must be >= 0; an
absolute time must not be earlier than the time of the command before it. The first
problem found is reported with its line number and reason and nothing is stored. When a
sequence starts, the absolute times are checked again against the start time.

Timing: a relative tag counts from the *scheduled* time of the previous command (the
start time for the first), so delays do not drift. The sequencer runs as a scheduler task:
at each activation it sends, in order, every command whose time has come (so times are
honoured to the task's period). A failed command aborts the sequence.
"""

from __future__ import annotations

import json
import shlex
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from fsw.core.commands import Arg, CommandArgs, CommandError, NoArgs, command
from fsw.core.component import Component, Services
from fsw.core.dispatcher import CommandDispatcher
from fsw.core.events import EventSpec, Severity
from fsw.core.telemetry import TelemetrySpec, TlmType

MAX_LINES = 1000
SLOTS = 16


class SequenceLine(BaseModel):
    """One time-tagged command: exactly one of ``rel_s`` / ``abs_s``."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    rel_s: float | None = Field(default=None, allow_inf_nan=False)
    abs_s: float | None = Field(default=None, allow_inf_nan=False)
    command: str = Field(min_length=1)
    args: dict[str, Any] = Field(default_factory=dict)
    #: line number in the source text (1-based); for data input, the index + 1
    line: int = 0

    @model_validator(mode="after")
    def _one_tag(self) -> SequenceLine:
        if (self.rel_s is None) == (self.abs_s is None):
            raise ValueError("give exactly one of rel_s (relative) or abs_s (absolute)")
        return self


class SequenceModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    lines: tuple[SequenceLine, ...] = Field(min_length=1, max_length=MAX_LINES)


class SequenceError(ValueError):
    """A sequence that cannot be stored or started: ``line`` and ``reason``."""

    def __init__(self, line: int, reason: str) -> None:
        super().__init__(f"line {line}: {reason}")
        self.line = line
        self.reason = reason


def _value(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def parse_text(text: str) -> SequenceModel:
    """Parse the text form (see module docstring) into a model; SequenceError if malformed."""
    lines = []
    for number, raw in enumerate(text.splitlines(), start=1):
        try:
            words = shlex.split(raw, comments=True)
        except ValueError as error:
            raise SequenceError(number, f"cannot split {raw!r}: {error}") from None
        if not words:
            continue
        if len(words) < 3:
            raise SequenceError(
                number, f"expected 'R|A <seconds> <command> [name=value ...]', got {raw!r}"
            )
        tag, when, name, *pairs = words
        if tag.upper() not in ("R", "A"):
            raise SequenceError(number, f"time tag {tag!r}: expected R (relative) or A (absolute)")
        try:
            seconds = float(when)
        except ValueError:
            raise SequenceError(number, f"time {when!r}: expected a number of seconds") from None
        args: dict[str, Any] = {}
        for pair in pairs:
            key, sep, val = pair.partition("=")
            if not sep or not key:
                raise SequenceError(number, f"argument {pair!r}: expected name=value")
            if key in args:
                raise SequenceError(number, f"argument {key!r} given twice")
            args[key] = _value(val)
        tag_field = "rel_s" if tag.upper() == "R" else "abs_s"
        try:
            lines.append(SequenceLine(**{tag_field: seconds}, command=name, args=args, line=number))
        except ValidationError as error:
            raise SequenceError(number, _first_error(error)) from None
    if not lines:
        raise SequenceError(0, "the sequence has no commands")
    if len(lines) > MAX_LINES:
        raise SequenceError(lines[MAX_LINES].line, f"more than {MAX_LINES} commands")
    return SequenceModel(lines=tuple(lines))


def _first_error(error: ValidationError) -> str:
    e = error.errors(include_url=False)[0]
    loc = ".".join(str(p) for p in e["loc"])
    return f"{loc + ': ' if loc else ''}{e['msg']} (got {e.get('input')!r})"


@dataclass(frozen=True, slots=True)
class Step:
    """One validated command of a stored sequence."""

    line: int
    relative: bool
    t_ns: int  # delay (relative) or absolute time [ns]
    opcode: int
    name: str
    args: CommandArgs


@dataclass(frozen=True, slots=True)
class StoredSequence:
    steps: tuple[Step, ...]


def compile_sequence(
    source: str | SequenceModel | dict[str, Any], dispatcher: CommandDispatcher
) -> StoredSequence:
    """Validate a whole sequence (commands, arguments, times); SequenceError at the first
    bad line."""
    if isinstance(source, str):
        model = parse_text(source)
    elif isinstance(source, SequenceModel):
        model = source
    else:
        try:
            model = SequenceModel.model_validate(source)
        except ValidationError as error:
            e = error.errors(include_url=False)[0]
            loc = e["loc"]
            number = int(loc[1]) + 1 if len(loc) > 1 and isinstance(loc[1], int) else 0
            raise SequenceError(number, _first_error(error)) from None
    steps = []
    known_t: int | None = None  # absolute time of the previous step, once it is known
    for index, ln in enumerate(model.lines):
        number = ln.line or index + 1
        try:
            entry, args = dispatcher.validate(ln.command, ln.args)
        except ValueError as error:
            raise SequenceError(number, str(error)) from None
        if ln.rel_s is not None:
            if ln.rel_s < 0:
                raise SequenceError(number, f"relative time {ln.rel_s:g} s is negative")
            t_ns = round(ln.rel_s * 1e9)
            if known_t is not None:
                known_t += t_ns
        else:
            assert ln.abs_s is not None
            if ln.abs_s < 0:
                raise SequenceError(number, f"absolute time {ln.abs_s:g} s is negative")
            t_ns = round(ln.abs_s * 1e9)
            if known_t is not None and t_ns < known_t:
                raise SequenceError(
                    number,
                    f"absolute time {ln.abs_s:g} s is before the previous command's time "
                    f"{known_t / 1e9:g} s (time goes backwards)",
                )
            known_t = t_ns
        steps.append(Step(number, ln.rel_s is not None, t_ns, entry.opcode, entry.name, args))
    return StoredSequence(tuple(steps))


def schedule(seq: StoredSequence, start_ns: int) -> list[int]:
    """Absolute time [ns] of every step when started at ``start_ns``; SequenceError if an
    absolute tag would lie before the time of the command before it."""
    times = []
    t = start_ns
    for step in seq.steps:
        if step.relative:
            t += step.t_ns
        else:
            if step.t_ns < t:
                raise SequenceError(
                    step.line,
                    f"absolute time {step.t_ns / 1e9:g} s is before the previous command's "
                    f"time {t / 1e9:g} s (sequence started at {start_ns / 1e9:g} s)",
                )
            t = step.t_ns
        times.append(t)
    return times


class StartArgs(CommandArgs):
    slot: int = Arg(ge=0, le=SLOTS - 1, description="stored sequence slot")


class Sequencer(Component):
    """Stores up to 16 validated sequences and runs one at a time as a scheduler task."""

    NAME = "sequencer"
    ID = 0x06
    DESCRIPTION = "stored, time-tagged command sequences, validated before they run"

    LOADED = EventSpec(1, Severity.INFO, "sequence slot {slot}: {steps} commands stored")
    REJECTED = EventSpec(2, Severity.WARNING, "sequence slot {slot} rejected: {reason}")
    STARTED = EventSpec(3, Severity.INFO, "sequence slot {slot} started ({steps} commands)")
    SENT = EventSpec(4, Severity.DEBUG, "sequence slot {slot} line {line}: {command}")
    COMPLETED = EventSpec(5, Severity.INFO, "sequence slot {slot} completed")
    ABORTED = EventSpec(
        6, Severity.WARNING, "sequence slot {slot} aborted at line {line}: {reason}"
    )

    STATE = TelemetrySpec(1, TlmType.STR, "", "idle or running")
    SLOT = TelemetrySpec(2, TlmType.I64, "", "running slot (-1 when idle)")
    LINE = TelemetrySpec(3, TlmType.I64, "", "source line of the next command (-1 when idle)")
    SENT_COUNT = TelemetrySpec(4, TlmType.U64, "", "commands sent by sequences")
    FAILED_COUNT = TelemetrySpec(5, TlmType.U64, "", "sequence commands that failed")

    def __init__(self, services: Services, dispatcher: CommandDispatcher) -> None:
        super().__init__(services)
        self.dispatcher = dispatcher
        self.slots: dict[int, StoredSequence] = {}
        self.running: int | None = None
        self._times: list[int] = []
        self._next = 0
        self.sent = 0
        self.failed = 0
        self._idle_tlm()

    def load(self, slot: int, source: str | SequenceModel | dict[str, Any]) -> StoredSequence:
        """Validate and store a sequence; SequenceError (and an event) if any line is bad."""
        if not isinstance(slot, int) or not 0 <= slot < SLOTS:
            raise ValueError(f"slot = {slot!r}: expected 0..{SLOTS - 1}")
        if slot == self.running:
            raise ValueError(f"slot {slot} is running: abort it first")
        try:
            seq = compile_sequence(source, self.dispatcher)
        except SequenceError as error:
            self.emit(self.REJECTED, slot=slot, reason=str(error))
            raise
        self.slots[slot] = seq
        self.emit(self.LOADED, slot=slot, steps=len(seq.steps))
        return seq

    def start(self, slot: int, now_ns: int | None = None) -> None:
        """Start a stored sequence at ``now_ns`` (default: the clock's time)."""
        if slot not in self.slots:
            raise CommandError(f"slot {slot}: no sequence stored (slots: {sorted(self.slots)})")
        if self.running is not None:
            raise CommandError(f"slot {self.running} is running: abort it first")
        now = self.clock.now_ns() if now_ns is None else now_ns
        seq = self.slots[slot]
        try:
            self._times = schedule(seq, now)
        except SequenceError as error:
            self.emit(self.REJECTED, slot=slot, reason=str(error))
            raise CommandError(str(error)) from None
        self.running = slot
        self._next = 0
        self.emit(self.STARTED, slot=slot, steps=len(seq.steps))
        self._running_tlm()

    def step(self) -> None:
        """The scheduler task: send every command whose time has come."""
        if self.running is None:
            return
        now = self.clock.now_ns()
        seq = self.slots[self.running]
        while self._next < len(seq.steps) and self._times[self._next] <= now:
            step = seq.steps[self._next]
            self._next += 1
            response = self.dispatcher.dispatch(step.opcode, step.args)
            self.sent += 1
            self.set_tlm(self.SENT_COUNT, self.sent)
            self.emit(self.SENT, slot=self.running, line=step.line, command=step.name)
            if not response.ok:
                self.failed += 1
                self.set_tlm(self.FAILED_COUNT, self.failed)
                self._abort(step.line, f"{step.name} failed: {response.message}")
                return
        if self._next >= len(seq.steps):
            self.emit(self.COMPLETED, slot=self.running)
            self.running = None
            self._idle_tlm()
        else:
            self._running_tlm()

    def _abort(self, line: int, reason: str) -> None:
        self.emit(self.ABORTED, slot=self.running, line=line, reason=reason)
        self.running = None
        self._idle_tlm()

    def _idle_tlm(self) -> None:
        self.set_tlm(self.STATE, "idle")
        self.set_tlm(self.SLOT, -1)
        self.set_tlm(self.LINE, -1)

    def _running_tlm(self) -> None:
        self.set_tlm(self.STATE, "running")
        self.set_tlm(self.SLOT, self.running)
        self.set_tlm(self.LINE, self.slots[self.running].steps[self._next].line)  # type: ignore[index]

    @command(1, StartArgs)
    def start_sequence(self, args: StartArgs) -> str:
        """Start a stored sequence now."""
        self.start(args.slot)
        return f"slot {args.slot} started"

    @command(2, NoArgs)
    def abort(self, args: NoArgs) -> str:
        """Abort the running sequence."""
        if self.running is None:
            raise CommandError("no sequence is running")
        line = (
            self.slots[self.running]
            .steps[min(self._next, len(self.slots[self.running].steps) - 1)]
            .line
        )
        self._abort(line, "ABORT command")
        return "aborted"
