"""Command dispatcher: routes an opcode (or ``component.NAME``) to its handler.

Every command goes through :meth:`CommandDispatcher.dispatch`, which validates the
arguments against the declared model (acceptance), calls the handler (start), and reports
completion or failure as a :class:`~fsw.core.commands.CommandResponse` and as events.
A rejected command changes nothing.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from fsw.core.commands import (
    CommandArgs,
    CommandError,
    CommandResponse,
    CommandSpec,
    NoArgs,
    Verification,
    command,
    validate_args,
)
from fsw.core.component import Component, Services
from fsw.core.events import EventSpec, Severity
from fsw.core.telemetry import TelemetrySpec, TlmType

_A, _S, _C, _F = (
    Verification.ACCEPTED,
    Verification.STARTED,
    Verification.COMPLETED,
    Verification.FAILED,
)


class _Entry:
    __slots__ = ("handler", "name", "opcode", "spec")

    def __init__(self, opcode: int, name: str, spec: CommandSpec, handler: Callable[..., Any]):
        self.opcode, self.name, self.spec, self.handler = opcode, name, spec, handler


class CommandDispatcher(Component):
    """The command table of one flight instance (itself a component: NOOP, counters)."""

    NAME = "cmd"
    ID = 0x02
    DESCRIPTION = "command dispatcher: acceptance, execution, verification"

    REJECTED = EventSpec(1, Severity.WARNING, "command {command} rejected: {reason}")
    FAILED = EventSpec(2, Severity.WARNING, "command {command} failed: {reason}")
    COMPLETED = EventSpec(3, Severity.INFO, "command {command} completed: {message}")
    NOOP_RECEIVED = EventSpec(4, Severity.INFO, "no-op command received (count {count})")

    ACCEPTED_COUNT = TelemetrySpec(1, TlmType.U64, "", "commands accepted")
    REJECTED_COUNT = TelemetrySpec(2, TlmType.U64, "", "commands rejected at acceptance")
    FAILED_COUNT = TelemetrySpec(3, TlmType.U64, "", "commands failed in execution")
    LAST_OPCODE = TelemetrySpec(4, TlmType.U64, "", "opcode of the last command received")

    def __init__(self, services: Services | None = None) -> None:
        super().__init__(services)
        self._by_opcode: dict[int, _Entry] = {}
        self._by_name: dict[str, _Entry] = {}
        self.accepted = self.rejected = self.failed = self.noops = 0
        self.register(self)

    def register(self, component: Component) -> None:
        """Add every command a component declares (opcodes must be unique)."""
        for opcode, name, spec, handler in component.command_handlers():
            if opcode in self._by_opcode:
                raise ValueError(
                    f"opcode 0x{opcode:04x} ({name}) already used by {self._by_opcode[opcode].name}"
                )
            entry = _Entry(opcode, name, spec, handler)
            self._by_opcode[opcode] = entry
            self._by_name[name] = entry

    def lookup(self, command: int | str) -> _Entry:
        """The table entry of an opcode or ``component.NAME``; ValueError if unknown."""
        entry = (
            self._by_opcode.get(command) if isinstance(command, int) else self._by_name.get(command)
        )
        if entry is None:
            what = f"0x{command:04x}" if isinstance(command, int) else repr(command)
            raise ValueError(f"unknown command {what}")
        return entry

    def validate(self, command: int | str, args: Any = None) -> tuple[_Entry, CommandArgs]:
        """Acceptance check only (no side effect): the entry and the validated arguments."""
        entry = self.lookup(command)
        return entry, validate_args(entry.name, entry.spec.args, args)

    def dispatch(
        self, command: int | str, args: Any = None, authority: str | None = None
    ) -> CommandResponse:
        """Validate, execute and verify one command; never raises for a bad command.

        A critical command (irreversible: it needs the operator's two-step arm) runs only
        with an ``authority``: ``"link"`` (the link's acceptor verified the arm) or
        ``"autonomy:<RULE>"`` for a rule the command's component declares in its
        ``AUTONOMY`` table (exported in the dictionary) while that component's
        ``autonomy_enabled(RULE)`` says the rule is on. Anything else — a stored
        sequence, an FDIR actionpoint, an app — is refused at acceptance.
        """
        opcode = command if isinstance(command, int) else -1
        name = str(command) if not isinstance(command, int) else f"0x{command:04x}"
        try:
            known = self.lookup(command)
            opcode, name = known.opcode, known.name
            if known.spec.critical:
                self._authorise(known, authority)
            entry, model = self.validate(command, args)
        except ValueError as error:
            self.rejected += 1
            self.set_tlm(self.REJECTED_COUNT, self.rejected)
            self.emit(self.REJECTED, command=name, reason=str(error))
            return CommandResponse(opcode, name, _F, (_F,), str(error), "acceptance")
        self.accepted += 1
        self.set_tlm(self.ACCEPTED_COUNT, self.accepted)
        self.set_tlm(self.LAST_OPCODE, entry.opcode)
        try:
            message = entry.handler(model)
        except (CommandError, ValueError) as error:
            return self._failed(entry, str(error))
        except Exception as error:  # a handler bug is contained like a task fault
            return self._failed(entry, f"{type(error).__name__}: {error}")
        message = "" if message is None else str(message)
        self.emit(self.COMPLETED, command=entry.name, message=message or "ok")
        return CommandResponse(entry.opcode, entry.name, _C, (_A, _S, _C), message)

    @staticmethod
    def _authorise(entry: _Entry, authority: str | None) -> None:
        """ValueError unless ``authority`` may run the critical command ``entry``."""
        if authority == "link":
            return
        owner = getattr(entry.handler, "__self__", None)
        rules = getattr(owner, "AUTONOMY", {})
        if authority is not None and authority.startswith("autonomy:"):
            rule = authority.removeprefix("autonomy:")
            if rule in rules and entry.name in rules[rule].commands:
                enabled = getattr(owner, "autonomy_enabled", None)
                if callable(enabled) and enabled(rule):
                    return
                raise ValueError(
                    f"{entry.name}: autonomy rule {rule} is off "
                    f"(switched by the critical {rules[rule].enable_command})"
                )
            raise ValueError(f"{entry.name} is critical; {rule!r} is no declared autonomy rule")
        raise ValueError(
            f"{entry.name} is critical: only through the operator's two-step arm over the "
            "link or a declared autonomy rule"
        )

    def _failed(self, entry: _Entry, reason: str) -> CommandResponse:
        self.failed += 1
        self.set_tlm(self.FAILED_COUNT, self.failed)
        self.emit(self.FAILED, command=entry.name, reason=reason)
        return CommandResponse(entry.opcode, entry.name, _F, (_A, _S, _F), reason, "execution")

    def table(self) -> list[tuple[int, str, CommandSpec]]:
        """(opcode, name, spec) of every registered command, by opcode."""
        return [
            (e.opcode, e.name, e.spec)
            for e in sorted(self._by_opcode.values(), key=lambda e: e.opcode)
        ]

    @command(1, NoArgs)
    def noop(self, args: NoArgs) -> str:
        """Do nothing but count and report (link check)."""
        self.noops += 1
        self.emit(self.NOOP_RECEIVED, count=self.noops)
        return f"noop {self.noops}"
