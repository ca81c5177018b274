"""Telemetry channels: declared once (id, type, units, limits), latest value + timestamp.

Components declare :class:`TelemetrySpec` class attributes; the :class:`TelemetryStore`
holds one :class:`Channel` per declared channel with its latest value, the time it was
written [ns] and a write counter (``seq``, so a limit checker can tell a fresh sample
from a stale one).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from fsw.core.clock import Clock


class TlmType(StrEnum):
    """Value type of a channel (what the ground decodes)."""

    F64 = "f64"
    I64 = "i64"
    U64 = "u64"
    BOOL = "bool"
    STR = "str"
    #: a structured record (list/dict of plain values), e.g. the per-task table
    RECORD = "record"


class LimitState(StrEnum):
    """Where a value sits against its limits."""

    NOMINAL = "nominal"
    YELLOW = "yellow"
    RED = "red"
    UNKNOWN = "unknown"


@dataclass(frozen=True, slots=True)
class Limits:
    """Yellow (warning) and red (alarm) limits, in the channel's units; None = no limit."""

    red_low: float | None = None
    yellow_low: float | None = None
    yellow_high: float | None = None
    red_high: float | None = None

    def __post_init__(self) -> None:
        order = [v for v in (self.red_low, self.yellow_low, self.yellow_high, self.red_high)]
        given = [v for v in order if v is not None]
        if any(not math.isfinite(v) for v in given):
            raise ValueError(f"limits {self}: every limit must be finite")
        if given != sorted(given):
            raise ValueError(
                f"limits {self}: expected red_low <= yellow_low <= yellow_high <= red_high"
            )

    def state(self, value: float) -> LimitState:
        """Limit state of ``value``."""
        if (self.red_low is not None and value < self.red_low) or (
            self.red_high is not None and value > self.red_high
        ):
            return LimitState.RED
        if (self.yellow_low is not None and value < self.yellow_low) or (
            self.yellow_high is not None and value > self.yellow_high
        ):
            return LimitState.YELLOW
        return LimitState.NOMINAL


@dataclass(frozen=True, slots=True)
class TelemetrySpec:
    """Declaration of one telemetry channel of a component.

    Args:
        local_id: id within the component, 1..255 (global id = component id * 256 + local).
        type: :class:`TlmType`.
        units: SI units of the value ("" for counts and flags).
        description: what it measures.
        limits: optional :class:`Limits`.
    """

    local_id: int
    type: TlmType
    units: str = ""
    description: str = ""
    limits: Limits | None = None
    name: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if not 1 <= self.local_id <= 255:
            raise ValueError(f"telemetry local_id = {self.local_id!r}: expected 1..255")
        object.__setattr__(self, "type", TlmType(self.type))

    def __set_name__(self, owner: object, name: str) -> None:
        if not self.name:
            object.__setattr__(self, "name", name)


class Channel:
    """One telemetry channel: latest ``value``, its time ``t_ns`` and write count ``seq``."""

    __slots__ = ("channel_id", "clock", "name", "seq", "spec", "t_ns", "value")

    def __init__(self, channel_id: int, name: str, spec: TelemetrySpec, clock: Clock) -> None:
        self.channel_id = channel_id
        self.name = name
        self.spec = spec
        self.clock = clock
        self.value: Any = None
        self.t_ns: int | None = None
        self.seq = 0

    def set(self, value: Any) -> None:
        """Write a new sample, stamped with the clock's time."""
        self.value = value
        self.t_ns = self.clock.now_ns()
        self.seq += 1

    def limit_state(self) -> LimitState:
        """The latest value against the declared limits (UNKNOWN before the first sample)."""
        if self.spec.limits is None:
            return LimitState.NOMINAL
        if self.value is None:
            return LimitState.UNKNOWN
        return self.spec.limits.state(float(self.value))


class TelemetryStore:
    """All channels of one flight instance, by global id and by ``component.NAME``."""

    def __init__(self, clock: Clock) -> None:
        self._clock = clock
        self._by_id: dict[int, Channel] = {}
        self._by_name: dict[str, Channel] = {}

    def register(self, channel_id: int, name: str, spec: TelemetrySpec) -> Channel:
        """Create the channel (once; registering the same id twice is an error)."""
        if channel_id in self._by_id:
            raise ValueError(
                f"telemetry id 0x{channel_id:04x} ({name}) already registered as "
                f"{self._by_id[channel_id].name}"
            )
        channel = Channel(channel_id, name, spec, self._clock)
        self._by_id[channel_id] = channel
        self._by_name[name] = channel
        return channel

    def channel(self, key: int | str) -> Channel:
        """The channel with global id ``key`` or name ``component.NAME``."""
        table: dict[Any, Channel] = self._by_id if isinstance(key, int) else self._by_name
        try:
            return table[key]
        except KeyError:
            raise ValueError(f"telemetry channel {key!r}: no such channel") from None

    def snapshot(self) -> dict[str, Any]:
        """``{name: value}`` of every channel (for housekeeping and tests)."""
        return {name: ch.value for name, ch in self._by_name.items()}

    def __iter__(self) -> Iterator[Channel]:
        return iter(self._by_id.values())
