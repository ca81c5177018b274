"""The fields every reading carries."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from hal.health import DeviceHealth, Fault


@dataclass(frozen=True, slots=True, kw_only=True)
class Reading:
    """Common part of every reading.

    ``t_s``: host clock time (seconds) when the reply was received, or when the attempt
    gave up. ``valid``: the values may be used. ``fault``: why not. ``flags``: names of the
    fields that were out of range (a reading with any flag is never valid).
    """

    t_s: float
    valid: bool = True
    fault: Fault = Fault.NONE
    flags: tuple[str, ...] = ()


class Device(Protocol):
    """What every device driver offers besides its own commands."""

    @property
    def health(self) -> DeviceHealth:
        """Link counters and state."""
        ...
