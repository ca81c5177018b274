"""Transports a driver talks through: a byte stream (UART-like) and a CAN frame bus.

Implementations live in ``drivers.transports`` (pyserial, python-can, in-memory pipes);
a driver only ever sees these protocols, so the same driver runs against a real board,
a bench emulator on a real port, or an in-process emulator.

Timeouts are the transport's business: ``read``/``receive`` return empty (``b""`` /
``None``) when nothing arrived within ``timeout_s`` seconds. In-memory transports never
sleep: they return at once when nothing is pending (a simulated clock does not move
while a driver waits).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable


class TransportError(OSError):
    """The port itself failed (closed, unplugged, OS error) — not a timeout."""


@runtime_checkable
class ByteStream(Protocol):
    """A bidirectional byte stream (UART, pty, TCP socket, in-memory pipe)."""

    def write(self, data: bytes) -> None:
        """Queue ``data`` for sending. Raises ``TransportError`` when the port failed."""
        ...

    def read(self, max_bytes: int, timeout_s: float) -> bytes:
        """Up to ``max_bytes`` bytes; ``b""`` when none arrived within ``timeout_s`` s."""
        ...

    def flush(self) -> None:
        """Block until queued output has been handed to the wire (no-op in memory)."""
        ...

    def discard_input(self) -> None:
        """Drop whatever input is buffered but not yet read."""
        ...

    def close(self) -> None:
        """Release the port; further use raises ``TransportError``."""
        ...


@dataclass(frozen=True, slots=True)
class CanFrame:
    """One CAN (or CAN FD) frame.

    ``arbitration_id``: 11-bit (standard) or 29-bit (``is_extended_id``) identifier.
    ``data``: payload, at most 8 bytes for classic CAN, 64 for CAN FD (``is_fd``).
    ``bitrate_switch``: CAN FD BRS flag. ``timestamp_s``: receive time (transport clock,
    seconds; 0.0 on frames built for sending).
    """

    arbitration_id: int
    data: bytes
    is_extended_id: bool = False
    is_fd: bool = False
    bitrate_switch: bool = False
    timestamp_s: float = 0.0


_new = object.__new__
_set_id, _set_data, _set_ext, _set_fd, _set_brs, _set_ts = (
    CanFrame.__dict__[f].__set__  # the slots' own setters (the frozen check is __setattr__)
    for f in (
        "arbitration_id", "data", "is_extended_id", "is_fd", "bitrate_switch", "timestamp_s",
    )
)  # fmt: skip


def make_can_frame(
    arbitration_id: int,
    data: bytes,
    is_extended_id: bool = False,
    is_fd: bool = False,
    bitrate_switch: bool = False,
    timestamp_s: float = 0.0,
) -> CanFrame:
    """``CanFrame(...)`` without the frozen dataclass's per-field ``object.__setattr__``
    (about 3× cheaper; for the per-frame paths of codecs and in-memory buses). The result
    is an ordinary, equal, immutable ``CanFrame``; no argument is checked."""
    f = _new(CanFrame)
    _set_id(f, arbitration_id)
    _set_data(f, data)
    _set_ext(f, is_extended_id)
    _set_fd(f, is_fd)
    _set_brs(f, bitrate_switch)
    _set_ts(f, timestamp_s)
    return f


@dataclass(frozen=True, slots=True)
class CanFilter:
    """Accept frames with ``(arbitration_id & can_mask) == (can_id & can_mask)``.

    ``extended``: when not None, also require the frame's ``is_extended_id`` to equal it.
    """

    can_id: int
    can_mask: int
    extended: bool | None = None

    def matches(self, frame: CanFrame) -> bool:
        """Whether ``frame`` passes this filter."""
        if self.extended is not None and frame.is_extended_id != self.extended:
            return False
        return (frame.arbitration_id & self.can_mask) == (self.can_id & self.can_mask)


@runtime_checkable
class CanBus(Protocol):
    """One node's view of a CAN bus (its own receive queue and acceptance filters)."""

    def send(self, frame: CanFrame) -> None:
        """Transmit ``frame``. Raises ``TransportError`` when the bus failed."""
        ...

    def receive(self, timeout_s: float) -> CanFrame | None:
        """The next accepted frame, or ``None`` when none arrived within ``timeout_s`` s."""
        ...

    def set_filters(self, filters: Sequence[CanFilter] | None) -> None:
        """Accept only frames matching any of ``filters`` (``None``: accept all)."""
        ...

    def close(self) -> None:
        """Leave the bus."""
        ...
