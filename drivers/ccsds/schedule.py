"""PUS service 11 on board: the time-based schedule of released telecommands.

An accepted TC[11,4] (:class:`~drivers.ccsds.pus.ScheduleInsert`) puts its activities in
a :class:`TimeBasedSchedule`; the flight side calls :meth:`TimeBasedSchedule.due` each
cycle with its clock's ``now_s`` and executes what comes out, in release-time order
(ties: insertion order). TC[11,1]/[11,2] enable/disable release (a disabled schedule
keeps its activities), TC[11,3] resets (drops all). The outer TC[11,4] was
authenticated by the acceptor, which also refused critical opcodes in it; an insert
whose activities do not all fit, or whose release time has already passed, changes
nothing and is refused with a ``ValueError`` naming the activity.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field

from drivers.ccsds import pus
from drivers.ccsds.errors import DecodeError
from drivers.ccsds.packets import TcPacket

DEFAULT_CAPACITY = 256


@dataclass(frozen=True, slots=True)
class Released:
    """A scheduled activity whose time has come: its decoded command and the inner TC."""

    release_t_s: float
    command: pus.TcPayload
    tc: TcPacket


@dataclass(slots=True)
class TimeBasedSchedule:
    capacity: int = DEFAULT_CAPACITY
    enabled: bool = True
    _heap: list[tuple[float, int, TcPacket]] = field(default_factory=list)
    _counter: int = 0

    def __len__(self) -> int:
        return len(self._heap)

    def apply(self, command: pus.TcPayload, now_s: float) -> None:
        """Carry out an accepted service-11 command (insert, enable, disable, reset)."""
        if isinstance(command, pus.ScheduleInsert):
            self.insert(command, now_s)
        elif isinstance(command, pus.ScheduleControl):
            if command.subtype == pus.SCHEDULE_ENABLE:
                self.enabled = True
            elif command.subtype == pus.SCHEDULE_DISABLE:
                self.enabled = False
            elif command.subtype == pus.SCHEDULE_RESET:
                self._heap.clear()
        else:
            raise ValueError(f"{type(command).__name__} is not a service-11 command")

    def insert(self, command: pus.ScheduleInsert, now_s: float) -> None:
        """All activities or none: checks capacity, times and inner payloads first."""
        if len(self._heap) + len(command.activities) > self.capacity:
            raise ValueError(
                f"schedule holds {len(self._heap)} of {self.capacity}; "
                f"{len(command.activities)} more do not fit"
            )
        for i, activity in enumerate(command.activities):
            if activity.release_t_s < now_s:
                raise ValueError(
                    f"activity {i}: release time {activity.release_t_s} s is before now {now_s} s"
                )
            inner = activity.tc
            try:
                pus.decode_tc_payload(inner.service, inner.subtype, inner.payload)
            except DecodeError as error:
                raise ValueError(f"activity {i}: {error}") from None
            if (inner.service, inner.subtype) != (8, pus.PERFORM_FUNCTION):
                raise ValueError(f"activity {i}: only TC[8,1] may be scheduled")
        for activity in command.activities:
            heapq.heappush(self._heap, (activity.release_t_s, self._counter, activity.tc))
            self._counter += 1

    def due(self, now_s: float) -> list[Released]:
        """Activities with release time <= ``now_s`` (none while disabled), removed."""
        out: list[Released] = []
        while self.enabled and self._heap and self._heap[0][0] <= now_s:
            t_s, _, tc = heapq.heappop(self._heap)
            out.append(Released(t_s, pus.decode_tc_payload(tc.service, tc.subtype, tc.payload), tc))
        return out
