"""Events: declared once (id, severity, format string), logged in a bounded ring.

An event is a timestamped, formatted message with a stable numeric id, like F Prime's
events and cFS EVS. Components declare :class:`EventSpec` objects as class attributes
(see :mod:`fsw.core.component`); the :class:`EventLog` keeps the newest ``capacity``
records, counts what it had to drop, and forwards each record to listeners (downlink,
console).
"""

from __future__ import annotations

import string
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

from fsw.core.clock import Clock


class Severity(IntEnum):
    """Event severity, lowest first."""

    DEBUG = 0
    INFO = 1
    WARNING = 2
    ERROR = 3
    FATAL = 4


def format_fields(fmt: str) -> tuple[str, ...]:
    """The named fields of a ``str.format`` string, in order (``"{a} {b:.1f}"`` -> a, b)."""
    names = []
    for _, name, _, _ in string.Formatter().parse(fmt):
        if name is None:
            continue
        if name == "" or name.isdigit():
            raise ValueError(f"event format {fmt!r}: fields must be named, got {{{name}}}")
        root = name.split(".")[0].split("[")[0]
        if root not in names:
            names.append(root)
    return tuple(names)


@dataclass(frozen=True, slots=True)
class EventSpec:
    """Declaration of one event of a component.

    Args:
        local_id: id within the component, 1..255 (global id = component id * 256 + local).
        severity: :class:`Severity`.
        format: ``str.format`` string with named fields, e.g. ``"task {task} overran"``.
        description: what it means for an operator.
    """

    local_id: int
    severity: Severity
    format: str
    description: str = ""
    name: str = field(default="", compare=False)
    fields: tuple[str, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        if not 1 <= self.local_id <= 255:
            raise ValueError(f"event local_id = {self.local_id!r}: expected 1..255")
        object.__setattr__(self, "severity", Severity(self.severity))
        object.__setattr__(self, "fields", format_fields(self.format))

    def __set_name__(self, owner: type, name: str) -> None:
        if not self.name:
            object.__setattr__(self, "name", name)


@dataclass(frozen=True, slots=True)
class EventRecord:
    """One logged event: time [ns], global id, names, severity, formatted text, arguments."""

    t_ns: int
    event_id: int
    component: str
    name: str
    severity: Severity
    text: str
    args: Mapping[str, Any]


class EventLog:
    """Bounded event log shared by every component of one flight instance.

    Args:
        clock: timestamps the records.
        capacity: number of newest records kept; older ones are dropped and counted.
    """

    def __init__(self, clock: Clock, capacity: int = 1024) -> None:
        if capacity < 1:
            raise ValueError(f"event log capacity = {capacity!r}: expected >= 1")
        self._clock = clock
        self._records: deque[EventRecord] = deque(maxlen=capacity)
        self.capacity = capacity
        #: records pushed out of the ring because it was full
        self.dropped = 0
        #: events emitted in total, and per severity
        self.total = 0
        self.count_by_severity = [0] * len(Severity)
        #: emitted events whose format failed (the record keeps the raw arguments)
        self.format_errors = 0
        #: exceptions raised by listeners (contained: a bad listener never stops the caller)
        self.listener_errors = 0
        self._listeners: list[Callable[[EventRecord], None]] = []

    def subscribe(self, listener: Callable[[EventRecord], None]) -> None:
        """Call ``listener(record)`` for every event from now on."""
        self._listeners.append(listener)

    def emit(self, event_id: int, spec: EventSpec, component: str, **args: Any) -> EventRecord:
        """Format and log one event; a bad format never raises, it is counted instead."""
        try:
            text = spec.format.format(**args)
        except (KeyError, ValueError, IndexError, TypeError, AttributeError) as error:
            self.format_errors += 1
            text = f"{spec.format} (format error {error!r}; args {args!r})"
        record = EventRecord(
            self._clock.now_ns(), event_id, component, spec.name, spec.severity, text, args
        )
        if len(self._records) == self.capacity:
            self.dropped += 1
        self._records.append(record)
        self.total += 1
        self.count_by_severity[spec.severity] += 1
        for listener in self._listeners:
            try:
                listener(record)
            except Exception:
                self.listener_errors += 1
        return record

    def records(self, min_severity: Severity = Severity.DEBUG) -> list[EventRecord]:
        """The kept records, oldest first, at or above ``min_severity``."""
        return [r for r in self._records if r.severity >= min_severity]

    def names(self) -> list[str]:
        """``component.NAME`` of every kept record, oldest first (handy in tests)."""
        return [f"{r.component}.{r.name}" for r in self._records]

    def __len__(self) -> int:
        return len(self._records)
