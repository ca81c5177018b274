"""Operator procedures: a TOML script of timed ground actions, run against any link.

A procedure file::

    name = "inflate drag device, module 1"
    description = "arm and fire the inflation valve once the battery allows it"

    [[steps]]
    action = "wait"                 # wait for a telemetry condition, with a timeout
    module = 1
    channel = "power.SOC"
    op = ">="                       # one of < <= == != >= >
    value = 0.5
    timeout_s = 60.0

    [[steps]]
    action = "send"                 # send a command (validated against the dictionary)
    module = 1
    command = "disposal.ARM"        # the app's own arm (disposal.INFLATE needs it)

    [[steps]]
    action = "send"
    module = 1
    command = "disposal.INFLATE"
    arm = true                      # critical command: this step sends the link's arm

    [[steps]]
    action = "send"
    module = 1
    command = "disposal.INFLATE"

    [[steps]]
    action = "delay"                # let simulated time pass
    duration_s = 5.0

    [[steps]]
    action = "check"                # the latest value must satisfy this now
    module = 1
    channel = "disposal.PRESSURE"
    op = ">"
    value = 1000.0

Every step may carry ``at_s`` (not before this many seconds after the procedure started)
and ``on_fail`` (``"abort"``, the default, or ``"continue"``). A ``wait`` is satisfied only
by a sample stamped at or after the wait began (``fresh = false`` accepts older ones).
Files are validated with pydantic; a bad one raises ``ValueError`` naming the step, the
field and the value. :func:`check_procedure` also checks command names, arguments and
channel names against a dictionary.

:class:`ProcedureRunner` is a state machine driven by simulated time: the SITL calls
``runner.step(t_s)`` once per step of its loop, and the runner calls the
:class:`ModuleLink` it was given. :class:`StationLink` is that link for a
:class:`~ground.station.GroundStation` and one :class:`~ground.link.RadioLink` per module.
"""

from __future__ import annotations

import enum
import operator
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal, Protocol

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

from ground.dictionary import Dictionary
from ground.link import RadioLink
from ground.station import GroundStation

OPS: dict[str, Callable[[Any, Any], bool]] = {
    "<": operator.lt,
    "<=": operator.le,
    "==": operator.eq,
    "!=": operator.ne,
    ">=": operator.ge,
    ">": operator.gt,
}


class _Step(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    at_s: float = Field(0.0, ge=0)
    on_fail: Literal["abort", "continue"] = "abort"
    note: str = ""


class SendStep(_Step):
    action: Literal["send"]
    module: int = Field(ge=1, le=2046)
    command: str = Field(min_length=1)
    args: dict[str, Any] = Field(default_factory=dict)
    arm: bool = False


class _Condition(_Step):
    module: int = Field(ge=1, le=2046)
    channel: str = Field(min_length=1)
    op: Literal["<", "<=", "==", "!=", ">=", ">"]
    value: float | int | bool | str

    def holds(self, value: Any) -> bool:
        try:
            return bool(OPS[self.op](value, self.value))
        except TypeError:
            return False

    def text(self) -> str:
        return f"module {self.module} {self.channel} {self.op} {self.value!r}"


class WaitStep(_Condition):
    action: Literal["wait"]
    timeout_s: float = Field(gt=0)
    fresh: bool = True


class CheckStep(_Condition):
    action: Literal["check"]


class DelayStep(_Step):
    action: Literal["delay"]
    duration_s: float = Field(ge=0)


Step = Annotated[SendStep | WaitStep | CheckStep | DelayStep, Field(discriminator="action")]


class Procedure(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(min_length=1)
    description: str = ""
    steps: list[Step] = Field(min_length=1)


def _describe(error: ValidationError, source: str) -> str:
    lines = []
    for e in error.errors():
        loc = list(e["loc"])
        where = []
        if len(loc) >= 2 and loc[0] == "steps" and isinstance(loc[1], int):
            where.append(f"step {loc[1] + 1}")
            loc = loc[2:]
            if loc and loc[0] in ("send", "wait", "check", "delay"):
                where[-1] += f" ({loc[0]})"
                loc = loc[1:]
        if loc:
            where.append(".".join(str(x) for x in loc))
        value = e.get("input")
        shown = "" if isinstance(value, dict) else f" = {value!r}"
        lines.append(f"{source}: {' '.join(where) or 'procedure'}{shown}: {e['msg']}")
    return "\n".join(lines)


def parse_procedure(data: Mapping[str, Any], source: str = "procedure") -> Procedure:
    """Validate procedure data; ``ValueError`` naming step, field and value if bad."""
    if not isinstance(data, Mapping):
        raise ValueError(f"{source}: a procedure is a table, got {type(data).__name__}")
    try:
        return TypeAdapter(Procedure).validate_python(dict(data))
    except ValidationError as error:
        raise ValueError(_describe(error, source)) from None


def load_procedure(path: str | Path) -> Procedure:
    p = Path(path)
    if not p.is_file():
        what = "is a folder, not a file" if p.is_dir() else "does not exist"
        raise FileNotFoundError(f"procedure file {str(p)!r} {what}")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"procedure file {str(p)!r} is not valid TOML: {error}") from None
    return parse_procedure(data, str(p))


def check_procedure(procedure: Procedure, dictionary: Dictionary) -> list[str]:
    """Problems of ``procedure`` against ``dictionary`` (empty list: none)."""
    problems = []
    for i, step in enumerate(procedure.steps, start=1):
        try:
            if isinstance(step, SendStep):
                cmd, _ = dictionary.encode_args(step.command, step.args)
                if step.arm and not cmd.critical:
                    problems.append(f"step {i}: {cmd.name} is not critical; arm = true is wrong")
            elif isinstance(step, WaitStep | CheckStep):
                dictionary.channel(step.channel)
        except ValueError as error:
            problems.append(f"step {i}: {error}")
    return problems


class ModuleLink(Protocol):
    """What a procedure runner needs from the ground side of the links."""

    def send_command(
        self, module: int, command: str, args: Mapping[str, Any], t_s: float, *, arm: bool = False
    ) -> None: ...

    def telemetry(self, module: int, channel: str, t_s: float) -> tuple[float, Any] | None:
        """Latest (on-board sample time, value) of ``channel`` the ground has by ``t_s``."""
        ...


class Status(enum.Enum):
    RUNNING = "running"
    PASSED = "passed"
    FAILED = "failed"


@dataclass(slots=True)
class StepResult:
    index: int
    action: str
    status: str  # "passed" | "failed" | "skipped"
    started_s: float
    ended_s: float
    detail: str = ""


@dataclass(slots=True)
class ProcedureRunner:
    """Runs ``procedure`` against ``link``; call :meth:`step` with increasing ``t_s``."""

    procedure: Procedure
    link: ModuleLink
    start_s: float = 0.0
    results: list[StepResult] = field(default_factory=list)
    status: Status = Status.RUNNING
    _index: int = 0
    _step_started_s: float | None = None
    _failed: bool = False

    def step(self, t_s: float) -> Status:
        """Advance as far as possible at time ``t_s``."""
        while self.status is Status.RUNNING:
            if self._index >= len(self.procedure.steps):
                self.status = Status.FAILED if self._failed else Status.PASSED
                break
            step = self.procedure.steps[self._index]
            if t_s < self.start_s + step.at_s:
                break
            if self._step_started_s is None:
                self._step_started_s = t_s
            outcome = self._run(step, t_s)
            if outcome is None:
                break  # still waiting
            ok, detail = outcome
            self.results.append(
                StepResult(
                    self._index + 1,
                    step.action,
                    "passed" if ok else "failed",
                    self._step_started_s,
                    t_s,
                    detail,
                )
            )
            self._index += 1
            self._step_started_s = None
            if not ok:
                self._failed = True
                if step.on_fail == "abort":
                    for j in range(self._index, len(self.procedure.steps)):
                        s = self.procedure.steps[j]
                        self.results.append(StepResult(j + 1, s.action, "skipped", t_s, t_s))
                    self.status = Status.FAILED
        return self.status

    def _run(self, step: Any, t_s: float) -> tuple[bool, str] | None:
        assert self._step_started_s is not None
        if isinstance(step, SendStep):
            try:
                self.link.send_command(step.module, step.command, step.args, t_s, arm=step.arm)
            except ValueError as error:
                return False, f"send refused: {error}"
            return True, f"sent {'arm ' if step.arm else ''}{step.command} to module {step.module}"
        if isinstance(step, DelayStep):
            if t_s - self._step_started_s >= step.duration_s:
                return True, f"waited {step.duration_s} s"
            return None
        sample = self.link.telemetry(step.module, step.channel, t_s)
        if isinstance(step, CheckStep):
            if sample is None:
                return False, f"check {step.text()}: no sample"
            ok = step.holds(sample[1])
            return ok, f"check {step.text()}: value {sample[1]!r} at {sample[0]} s"
        fresh = sample is not None and (not step.fresh or sample[0] >= self._step_started_s)
        if fresh and step.holds(sample[1]):  # type: ignore[index]
            return True, f"wait {step.text()}: value {sample[1]!r} at {sample[0]} s"  # type: ignore[index]
        if t_s - self._step_started_s >= step.timeout_s:
            last = "no sample" if sample is None else f"last {sample[1]!r} at {sample[0]} s"
            return False, f"wait {step.text()}: timed out after {step.timeout_s} s ({last})"
        return None

    def run(
        self, dt_s: float, until_s: float, advance: Callable[[float], None] | None = None
    ) -> Status:
        """Step from ``start_s`` every ``dt_s`` until done or ``until_s``; ``advance(t)``
        (e.g. the SITL's step, or :meth:`StationLink.pump`) is called before each step."""
        if not dt_s > 0:
            raise ValueError(f"dt_s={dt_s} must be > 0")
        k = 0
        while self.status is Status.RUNNING:
            t = self.start_s + k * dt_s
            if t > until_s:
                break
            if advance is not None:
                advance(t)
            self.step(t)
            k += 1
        return self.status

    def report(self) -> dict[str, Any]:
        return {
            "ok": self.status is Status.PASSED,
            "procedure": self.procedure.name,
            "status": self.status.value,
            "steps": [
                {
                    "step": r.index,
                    "action": r.action,
                    "status": r.status,
                    "started_s": r.started_s,
                    "ended_s": r.ended_s,
                    "detail": r.detail,
                }
                for r in self.results
            ],
        }


class StationLink:
    """:class:`ModuleLink` over a :class:`GroundStation` and a :class:`RadioLink` per module.

    The SITL wiring, once per simulation step at time ``t_s``:

    1. ``for frame in station_link.uplink_deliveries(module, t_s)``: hand each frame's
       bytes to that module's radio (its acceptor decides);
    2. whatever the module's radio transmits: ``station_link.downlink_send(module, t_s,
       frame)``;
    3. ``station_link.pump(t_s)``: frames that reached the ground are archived;
    4. ``runner.step(t_s)``.
    """

    def __init__(self, station: GroundStation, links: Mapping[int, RadioLink]) -> None:
        self.station = station
        self.links = dict(links)

    def _link(self, module: int) -> RadioLink:
        if module not in self.links:
            raise ValueError(f"no radio link to module {module}; have {sorted(self.links)}")
        return self.links[module]

    def send_command(
        self, module: int, command: str, args: Mapping[str, Any], t_s: float, *, arm: bool = False
    ) -> None:
        link = self._link(module)
        uplink = self.station.command(module, command, dict(args), arm=arm)
        link.uplink.send(t_s, uplink.frame)

    def uplink_deliveries(self, module: int, t_s: float) -> list[bytes]:
        return [d.frame for d in self._link(module).uplink.poll(t_s)]

    def downlink_send(self, module: int, t_s: float, frame: bytes) -> None:
        self._link(module).downlink.send(t_s, frame)

    def pump(self, t_s: float) -> int:
        """Archive every frame that has reached the ground by ``t_s``; returns the count."""
        n = 0
        for module, link in self.links.items():
            for d in link.downlink.poll(t_s):
                self.station.receive(module, d.t_s, d.frame)
                n += 1
        return n

    def telemetry(self, module: int, channel: str, t_s: float) -> tuple[float, Any] | None:
        return self.station.archive.latest(channel, module=module, received_by_s=t_s)
