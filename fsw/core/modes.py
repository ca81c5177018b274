"""Mission modes (SPEC.md §1) and the table of allowed transitions.

Sequence: ``STOWED → DEPLOYED → SEPARATION → APPROACH → CAPTURE → LATCHED → MAPPING →
DISPOSAL``, plus ``SAFE`` reachable from every mode.

Allowed transitions (:data:`TRANSITIONS`):

* forward, one step along the sequence (no phase is skipped);
* any mode → ``SAFE``;
* ``CAPTURE → APPROACH``: an aborted capture backs off and retries;
* ``SAFE →`` recovery targets ``DEPLOYED, SEPARATION, APPROACH, LATCHED, MAPPING,
  DISPOSAL`` — but only a mode no later in the sequence than the one SAFE was entered
  from (SAFE is never a short-cut past a phase). Not recoverable from SAFE: ``STOWED``
  (a released module cannot be re-stowed) and ``CAPTURE`` (contact is only entered from
  ``APPROACH``, under control).

A request for the current mode is accepted and does nothing. Everything else is
rejected with a ``TRANSITION_REJECTED`` event and changes nothing.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from enum import StrEnum

from fsw.core.commands import Arg, CommandArgs, CommandError, command
from fsw.core.component import Component, Services
from fsw.core.events import EventSpec, Severity
from fsw.core.telemetry import TelemetrySpec, TlmType


class Mode(StrEnum):
    """Mission phases of one module, in sequence order, and SAFE."""

    SAFE = "SAFE"
    STOWED = "STOWED"
    DEPLOYED = "DEPLOYED"
    SEPARATION = "SEPARATION"
    APPROACH = "APPROACH"
    CAPTURE = "CAPTURE"
    LATCHED = "LATCHED"
    MAPPING = "MAPPING"
    DISPOSAL = "DISPOSAL"


#: the mission sequence (SPEC.md §1), SAFE excluded
SEQUENCE: tuple[Mode, ...] = (
    Mode.STOWED,
    Mode.DEPLOYED,
    Mode.SEPARATION,
    Mode.APPROACH,
    Mode.CAPTURE,
    Mode.LATCHED,
    Mode.MAPPING,
    Mode.DISPOSAL,
)
#: where SAFE may recover to (further limited to modes no later than the pre-SAFE mode)
SAFE_RECOVERY: frozenset[Mode] = frozenset(
    {Mode.DEPLOYED, Mode.SEPARATION, Mode.APPROACH, Mode.LATCHED, Mode.MAPPING, Mode.DISPOSAL}
)


def _table() -> dict[Mode, frozenset[Mode]]:
    table: dict[Mode, set[Mode]] = {m: {Mode.SAFE} for m in SEQUENCE}
    for a, b in itertools.pairwise(SEQUENCE):
        table[a].add(b)
    table[Mode.CAPTURE].add(Mode.APPROACH)
    table[Mode.SAFE] = set(SAFE_RECOVERY)
    return {m: frozenset(t) for m, t in table.items()}


#: allowed transitions: mode -> modes it may go to (before the SAFE-recovery rule)
TRANSITIONS: dict[Mode, frozenset[Mode]] = _table()


def check_transition(current: Mode, target: Mode, safe_from: Mode | None) -> str | None:
    """None if ``current -> target`` is allowed, else the reason it is not.

    ``safe_from`` is the mode SAFE was entered from (used only when current is SAFE).
    """
    if target is current:
        return None
    if target not in TRANSITIONS[current]:
        allowed = ", ".join(sorted(m.value for m in TRANSITIONS[current]))
        return f"{current.value} -> {target.value} is not allowed (from {current.value}: {allowed})"
    if (
        current is Mode.SAFE
        and safe_from is not None
        and safe_from is not Mode.SAFE
        and SEQUENCE.index(target) > SEQUENCE.index(safe_from)
    ):
        return (
            f"SAFE -> {target.value} is not allowed: SAFE was entered from "
            f"{safe_from.value}, recovery may not go past it"
        )
    return None


class SetModeArgs(CommandArgs):
    mode: Mode = Arg(description="target mode")


class ModeManager(Component):
    """The current mission mode of one module; the only place it changes."""

    NAME = "modes"
    ID = 0x04
    DESCRIPTION = "mission modes (SAFE + SPEC.md §1 phases) and their transition table"

    CHANGED = EventSpec(1, Severity.INFO, "mode {old} -> {new} ({reason})")
    TRANSITION_REJECTED = EventSpec(2, Severity.WARNING, "mode change rejected: {reason}")
    ENTERED_SAFE = EventSpec(3, Severity.WARNING, "entered SAFE from {old}: {reason}")

    MODE = TelemetrySpec(1, TlmType.STR, "", "current mode")
    TRANSITIONS_COUNT = TelemetrySpec(2, TlmType.U64, "", "mode changes since boot")
    REJECTED_COUNT = TelemetrySpec(3, TlmType.U64, "", "mode changes rejected")

    def __init__(self, services: Services | None = None, initial: Mode = Mode.STOWED) -> None:
        super().__init__(services)
        self.mode = Mode(initial)
        #: the mode SAFE was last entered from (None while never in SAFE)
        self.safe_from: Mode | None = None
        self.changes = 0
        self.rejections = 0
        self.last_change_commanded = False
        self._listeners: list[Callable[[Mode, Mode], None]] = []
        self.set_tlm(self.MODE, self.mode.value)

    def on_change(self, listener: Callable[[Mode, Mode], None]) -> None:
        """Call ``listener(old, new)`` after every mode change."""
        self._listeners.append(listener)

    def request(self, target: Mode | str, reason: str = "command", commanded: bool = False) -> bool:
        """Change mode if the table allows it; False (and an event) if not. ``commanded``:
        asked for by a ground command (``last_change_commanded``: autonomy rules that
        must fire only in the mission's own sequence read it)."""
        try:
            target = Mode(target)
        except ValueError:
            self._reject(f"unknown mode {target!r} (modes: {', '.join(m.value for m in Mode)})")
            return False
        why = check_transition(self.mode, target, self.safe_from)
        if why is not None:
            self._reject(why)
            return False
        if target is self.mode:
            return True
        old = self.mode
        self.last_change_commanded = commanded
        if target is Mode.SAFE:
            self.safe_from = old
            self.emit(self.ENTERED_SAFE, old=old.value, reason=reason)
        self.mode = target
        self.changes += 1
        self.set_tlm(self.MODE, target.value)
        self.set_tlm(self.TRANSITIONS_COUNT, self.changes)
        self.emit(self.CHANGED, old=old.value, new=target.value, reason=reason)
        for listener in self._listeners:
            listener(old, target)
        return True

    def _reject(self, reason: str) -> None:
        self.rejections += 1
        self.set_tlm(self.REJECTED_COUNT, self.rejections)
        self.emit(self.TRANSITION_REJECTED, reason=reason)

    @command(1, SetModeArgs)
    def set_mode(self, args: SetModeArgs) -> str:
        """Request a mode change (checked against the transition table)."""
        if not self.request(args.mode, "command", commanded=True):
            raise CommandError(check_transition(self.mode, args.mode, self.safe_from) or "")
        return f"mode {self.mode.value}"

    @command(2)
    def enter_safe(self, args: CommandArgs) -> str:
        """Enter SAFE from any mode (FDIR and operators)."""
        self.request(Mode.SAFE, "ENTER_SAFE command")
        return "mode SAFE"
