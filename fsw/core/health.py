"""Health: task liveness, a telemetry limit checker (like cFS LC) and the watchdog kick.

Liveness
    A task is *alive* over a watchdog period if it completed at least one activation in
    that period and is not faulted, disabled or finished. The watchdog is kicked at the end
    of a period only if every **critical** task was alive; otherwise the kick is withheld
    (``WATCHDOG_WITHHELD`` names the tasks), so a hung or faulted critical task lets the
    hardware watchdog expire and reset the computer. (In this cooperative scheduler a task
    that truly hangs stops every task, the health task included: no kick either.)

Limit checker
    *Watchpoints* compare a telemetry channel with a threshold (``<, <=, >, >=, ==, !=``)
    on every **new** sample (a channel's write counter, so a slow channel is not counted
    twice); a watchpoint is *tripped* after ``persistence`` consecutive failing samples and
    clears on the first passing one. *Actionpoints* combine watchpoints (``any`` / ``all``);
    when one becomes true it fires once — an ``ACTION_FIRED`` event and, optionally, a
    command through the dispatcher (e.g. ``modes.ENTER_SAFE``) — and re-arms when it
    becomes false again. Tables are checked entirely when loaded: unknown channels,
    watchpoints or commands and invalid command arguments are rejected with the reason.
"""

from __future__ import annotations

import operator
from collections.abc import Callable
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from fsw.core.clock import Clock
from fsw.core.commands import Arg, CommandArgs, CommandError, NoArgs, command
from fsw.core.component import Component, Services
from fsw.core.dispatcher import CommandDispatcher
from fsw.core.events import EventSpec, Severity
from fsw.core.parameters import ParameterSpec
from fsw.core.scheduler import ACTIVE, Scheduler
from fsw.core.telemetry import Channel, TelemetrySpec, TlmType

_OPS: dict[str, Callable[[Any, Any], bool]] = {
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
    "==": operator.eq,
    "!=": operator.ne,
}


class WatchpointConfig(BaseModel):
    """``channel op threshold`` failing for ``persistence`` consecutive new samples."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    id: int = Field(ge=1, le=65535)
    channel: str
    op: Literal["<", "<=", ">", ">=", "==", "!="]
    threshold: float = Field(allow_inf_nan=False)
    persistence: int = Field(default=1, ge=1, le=10_000)


class ActionpointConfig(BaseModel):
    """When ``logic`` of its watchpoints is tripped: an event and optionally a command."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    id: int = Field(ge=1, le=65535)
    watchpoints: tuple[int, ...] = Field(min_length=1)
    logic: Literal["any", "all"] = "any"
    message: str = Field(min_length=1, max_length=200)
    command: str | None = None
    args: dict[str, Any] = Field(default_factory=dict)
    enabled: bool = True


class LimitTables(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    watchpoints: tuple[WatchpointConfig, ...] = ()
    actionpoints: tuple[ActionpointConfig, ...] = ()


class SoftwareWatchdog:
    """A watchdog timer on a clock: expires ``timeout_ns`` after the last kick.

    Stands in for the hardware watchdog (a HAL device later); ``kick`` is what the health
    component calls.
    """

    def __init__(self, clock: Clock, timeout_ns: int) -> None:
        if timeout_ns <= 0:
            raise ValueError(f"watchdog timeout_ns = {timeout_ns!r}: expected > 0")
        self.clock = clock
        self.timeout_ns = timeout_ns
        self.last_kick_ns = clock.now_ns()
        self.kicks = 0

    def kick(self) -> None:
        self.last_kick_ns = self.clock.now_ns()
        self.kicks += 1

    def expired(self) -> bool:
        return self.clock.now_ns() - self.last_kick_ns > self.timeout_ns


class _Watchpoint:
    __slots__ = ("channel", "config", "count", "evaluations", "fn", "last_seq", "tripped")

    def __init__(self, config: WatchpointConfig, channel: Channel) -> None:
        self.config = config
        self.channel = channel
        self.fn = _OPS[config.op]
        self.last_seq = channel.seq
        self.count = 0
        self.tripped = False
        self.evaluations = 0


class _Actionpoint:
    __slots__ = ("active", "args", "config", "enabled", "fires", "watchpoints")

    def __init__(self, config: ActionpointConfig, watchpoints: list[_Watchpoint], args: Any):
        self.config = config
        self.watchpoints = watchpoints
        self.args = args
        self.enabled = config.enabled
        self.active = False
        self.fires = 0


class ActionpointArgs(CommandArgs):
    actionpoint: int = Arg(ge=1, le=65535, description="actionpoint id")
    enabled: bool = Arg(description="true to enable, false to disable")


class Health(Component):
    """Liveness, limit checking and the watchdog kick of one flight instance."""

    NAME = "health"
    ID = 0x05
    DESCRIPTION = "task liveness, telemetry limit checker (watchpoints/actionpoints), watchdog"

    WATCHDOG_WITHHELD = EventSpec(
        1, Severity.ERROR, "watchdog not kicked: critical task(s) {tasks} did not run"
    )
    WATCHDOG_RESUMED = EventSpec(2, Severity.INFO, "watchdog kicks resumed")
    ACTION_FIRED = EventSpec(
        3, Severity.WARNING, "actionpoint {ap}: {message} ({detail})", "a limit action fired"
    )
    ACTION_CMD_FAILED = EventSpec(4, Severity.ERROR, "actionpoint {ap}: command failed: {reason}")
    WATCHPOINT_ERROR = EventSpec(
        5, Severity.WARNING, "watchpoint {wp}: channel {channel} value {value!r} not comparable"
    )
    TABLES_LOADED = EventSpec(
        6, Severity.INFO, "{watchpoints} watchpoints, {actionpoints} actionpoints"
    )

    KICKS = TelemetrySpec(1, TlmType.U64, "", "watchdog kicks")
    WITHHELD = TelemetrySpec(2, TlmType.U64, "", "watchdog periods without a kick")
    LIVENESS = TelemetrySpec(3, TlmType.RECORD, "", "per task: alive over the last period")
    ACTION_FIRES = TelemetrySpec(4, TlmType.U64, "", "actionpoint firings")
    TRIPPED = TelemetrySpec(5, TlmType.RECORD, "", "ids of tripped watchpoints")

    KICK_PERIOD = ParameterSpec(
        1, 1.0, ge=0.02, le=60.0, units="s", description="watchdog period: liveness window"
    )

    def __init__(
        self,
        services: Services,
        scheduler: Scheduler,
        dispatcher: CommandDispatcher,
        kick: Callable[[], None] | None = None,
    ) -> None:
        super().__init__(services)
        self.scheduler = scheduler
        self.dispatcher = dispatcher
        self.kick = kick
        self.kicks = 0
        self.withheld = 0
        self.fires = 0
        self._withholding = False
        self._period_start_ns: int | None = None
        self._marks: dict[str, int] = {}
        self._watchpoints: list[_Watchpoint] = []
        self._actionpoints: list[_Actionpoint] = []

    # -------------------------------------------------------------- tables
    def load_tables(self, tables: LimitTables | dict[str, Any]) -> None:
        """Check and install watchpoint/actionpoint tables; ValueError (nothing changed)."""
        tables = tables if isinstance(tables, LimitTables) else LimitTables.model_validate(tables)
        telemetry = self.services.telemetry
        wps: dict[int, _Watchpoint] = {}
        for i, wp in enumerate(tables.watchpoints):
            if wp.id in wps:
                raise ValueError(f"watchpoints[{i}]: id {wp.id} is used twice")
            try:
                channel = telemetry.channel(wp.channel)
            except ValueError:
                raise ValueError(
                    f"watchpoints[{i}] (id {wp.id}): channel = {wp.channel!r} is not a "
                    "telemetry channel"
                ) from None
            wps[wp.id] = _Watchpoint(wp, channel)
        aps: list[_Actionpoint] = []
        seen: set[int] = set()
        for i, ap in enumerate(tables.actionpoints):
            if ap.id in seen:
                raise ValueError(f"actionpoints[{i}]: id {ap.id} is used twice")
            seen.add(ap.id)
            missing = [w for w in ap.watchpoints if w not in wps]
            if missing:
                raise ValueError(f"actionpoints[{i}] (id {ap.id}): no watchpoint {missing}")
            args = None
            if ap.command is not None:
                try:
                    _, args = self.dispatcher.validate(ap.command, ap.args)
                except ValueError as error:
                    raise ValueError(f"actionpoints[{i}] (id {ap.id}): {error}") from None
            aps.append(_Actionpoint(ap, [wps[w] for w in ap.watchpoints], args))
        self._watchpoints = list(wps.values())
        self._actionpoints = aps
        self.emit(self.TABLES_LOADED, watchpoints=len(wps), actionpoints=len(aps))

    # -------------------------------------------------------------- the task
    def step(self) -> None:
        """One health activation: limit checks now, liveness + kick once per period."""
        self.check_limits()
        t = self.scheduler.frame_t_ns
        if self._period_start_ns is None:
            self._start_period(t)
            return
        if t - self._period_start_ns >= round(self.param(self.KICK_PERIOD) * 1e9):
            self.end_period()
            self._start_period(t)

    def _start_period(self, t_ns: int) -> None:
        self._period_start_ns = t_ns
        self._marks = {name: task.activations for name, task in self.scheduler.tasks.items()}

    def liveness(self) -> dict[str, bool]:
        """Per task: ran at least once since the period started, and still active."""
        marks = self._marks
        return {
            name: task.state == ACTIVE and task.activations > marks.get(name, -1)
            for name, task in self.scheduler.tasks.items()
        }

    def end_period(self) -> bool:
        """Close a watchdog period: kick if every critical task ran; True if kicked."""
        alive = self.liveness()
        self.set_tlm(self.LIVENESS, alive)
        dead = [n for n, t in self.scheduler.tasks.items() if t.critical and not alive[n]]
        if dead:
            self.withheld += 1
            self.set_tlm(self.WITHHELD, self.withheld)
            if not self._withholding:
                self.emit(self.WATCHDOG_WITHHELD, tasks=", ".join(dead))
            self._withholding = True
            return False
        if self._withholding:
            self.emit(self.WATCHDOG_RESUMED)
        self._withholding = False
        if self.kick is not None:
            self.kick()
        self.kicks += 1
        self.set_tlm(self.KICKS, self.kicks)
        return True

    def check_limits(self) -> None:
        """Evaluate every watchpoint on new samples, then every actionpoint."""
        changed = False
        for wp in self._watchpoints:
            ch = wp.channel
            if ch.seq == wp.last_seq:
                continue
            wp.last_seq = ch.seq
            value = ch.value
            try:
                failing = bool(wp.fn(float(value), wp.config.threshold))
            except (TypeError, ValueError):
                self.emit(self.WATCHPOINT_ERROR, wp=wp.config.id, channel=ch.name, value=value)
                continue
            wp.evaluations += 1
            wp.count = wp.count + 1 if failing else 0
            tripped = wp.count >= wp.config.persistence
            changed |= tripped != wp.tripped
            wp.tripped = tripped
        if changed:
            self.set_tlm(self.TRIPPED, [wp.config.id for wp in self._watchpoints if wp.tripped])
        for ap in self._actionpoints:
            states = [wp.tripped for wp in ap.watchpoints]
            active = any(states) if ap.config.logic == "any" else all(states)
            if active and not ap.active and ap.enabled:
                self._fire(ap)
            ap.active = active

    def _fire(self, ap: _Actionpoint) -> None:
        ap.fires += 1
        self.fires += 1
        self.set_tlm(self.ACTION_FIRES, self.fires)
        detail = ", ".join(
            f"{wp.channel.name} = {wp.channel.value!r} {wp.config.op} {wp.config.threshold:g} "
            f"x{wp.count}"
            for wp in ap.watchpoints
            if wp.tripped
        )
        self.emit(self.ACTION_FIRED, ap=ap.config.id, message=ap.config.message, detail=detail)
        if ap.config.command is not None:
            response = self.dispatcher.dispatch(ap.config.command, ap.args)
            if not response.ok:
                self.emit(self.ACTION_CMD_FAILED, ap=ap.config.id, reason=response.message)

    def watchpoint_state(self) -> list[dict[str, Any]]:
        return [
            {
                "id": wp.config.id,
                "channel": wp.channel.name,
                "count": wp.count,
                "tripped": wp.tripped,
                "evaluations": wp.evaluations,
            }
            for wp in self._watchpoints
        ]

    # -------------------------------------------------------------- commands
    @command(1, ActionpointArgs)
    def set_actionpoint(self, args: ActionpointArgs) -> str:
        """Enable or disable one actionpoint."""
        for ap in self._actionpoints:
            if ap.config.id == args.actionpoint:
                ap.enabled = args.enabled
                return f"actionpoint {ap.config.id} {'enabled' if args.enabled else 'disabled'}"
        known = [ap.config.id for ap in self._actionpoints]
        raise CommandError(f"actionpoint {args.actionpoint}: no such actionpoint ({known})")

    @command(2, NoArgs)
    def reset_limits(self, args: NoArgs) -> str:
        """Clear every watchpoint count and re-arm every actionpoint."""
        for wp in self._watchpoints:
            wp.count, wp.tripped = 0, False
        for ap in self._actionpoints:
            ap.active = False
        return "limit checker reset"
