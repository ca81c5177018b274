"""The parameter service: commands and events around the :class:`ParameterStore`.

``load()`` at boot reads the parameter file; a missing, truncated, corrupt or invalid
file restores every default and raises a ``LOAD_FAILED`` event with the reason — it
never stops the boot. Ground changes parameters with ``SET_PARAM`` (type and range
checked) and makes them persistent with ``SAVE`` (atomic write).
"""

from __future__ import annotations

import os
from pathlib import Path

from fsw.core.commands import Arg, CommandArgs, CommandError, NoArgs, command
from fsw.core.component import Component, Services
from fsw.core.events import EventSpec, Severity
from fsw.core.parameters import LoadResult
from fsw.core.telemetry import TelemetrySpec, TlmType


class SetParamArgs(CommandArgs):
    name: str = Arg(description="parameter name, component.NAME")
    value: bool | int | float = Arg(description="new value (the parameter's type and range)")


class ParameterService(Component):
    """Loads, saves and changes the parameters of one flight instance."""

    NAME = "params"
    ID = 0x03
    DESCRIPTION = "parameter store: defaults, ranges, CRC-protected persistence"

    LOADED = EventSpec(1, Severity.INFO, "parameters loaded: {reason}")
    LOAD_FAILED = EventSpec(
        2, Severity.WARNING, "parameter file rejected, defaults restored: {reason}"
    )
    SAVED = EventSpec(3, Severity.INFO, "parameters saved to {path}")
    SAVE_FAILED = EventSpec(4, Severity.ERROR, "parameters not saved to {path}: {reason}")
    CHANGED = EventSpec(5, Severity.INFO, "parameter {name} = {value!r}")
    DEFAULTS = EventSpec(6, Severity.INFO, "every parameter reset to its default")
    MISSING = EventSpec(7, Severity.INFO, "parameters not in the file keep defaults: {names}")

    LOAD_OK = TelemetrySpec(1, TlmType.BOOL, "", "the last load used the file (not defaults)")
    CHANGES = TelemetrySpec(2, TlmType.U64, "", "parameter changes by command")

    def __init__(
        self, services: Services | None = None, path: str | os.PathLike[str] | None = None
    ) -> None:
        super().__init__(services)
        self.store = self.services.parameters
        self.path = None if path is None else Path(path)
        self.changes = 0

    def load(self) -> LoadResult:
        """Read the parameter file (defaults and an event on any problem)."""
        if self.path is None:
            result = LoadResult(False, "no parameter file configured")
        else:
            result = self.store.load(self.path)
        self.set_tlm(self.LOAD_OK, result.ok)
        if result.ok:
            self.emit(self.LOADED, reason=result.reason)
            if result.missing:
                self.emit(self.MISSING, names=", ".join(result.missing))
        else:
            self.emit(self.LOAD_FAILED, reason=result.reason)
        return result

    @command(1, SetParamArgs)
    def set_param(self, args: SetParamArgs) -> str:
        """Change one parameter (checked against its type and range)."""
        value = self.store.set(args.name, args.value)
        self.changes += 1
        self.set_tlm(self.CHANGES, self.changes)
        self.emit(self.CHANGED, name=args.name, value=value)
        return f"{args.name} = {value!r}"

    @command(2, NoArgs)
    def save(self, args: NoArgs) -> str:
        """Write every current value to the parameter file (atomically)."""
        if self.path is None:
            raise CommandError("no parameter file configured")
        try:
            self.store.save(self.path)
        except OSError as error:
            self.emit(self.SAVE_FAILED, path=str(self.path), reason=str(error))
            raise CommandError(f"save to {self.path} failed: {error}") from None
        self.emit(self.SAVED, path=str(self.path))
        return f"saved to {self.path}"

    @command(3, NoArgs, "Reload the parameter file (defaults if it is bad)")
    def reload(self, args: NoArgs) -> str:
        result = self.load()
        if not result.ok:
            raise CommandError(f"defaults restored: {result.reason}")
        return result.reason

    @command(4, NoArgs)
    def reset_defaults(self, args: NoArgs) -> str:
        """Every parameter back to its default (not saved until SAVE)."""
        self.store.reset()
        self.emit(self.DEFAULTS)
        return "defaults restored"
