"""The flight software's packet link to the ground and to the other modules.

What the apps see of the UHF link once telecommands have been deframed, authenticated
and checked (anti-replay, destination, arm-before-execute) by the driver side:
``poll(now_s)`` gives accepted telecommands, rejections (to count and report) and
crosslink messages from the other modules; ``send_*`` put telemetry, events, command
completion reports and crosslink messages on the air. The implementation
(``drivers.packet_link.RadioPacketLink``) wraps the UHF radio driver with the CCSDS/PUS
layer of ``drivers.ccsds``; tests use a fake. Imports nothing of the project but
``hal``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from hal.health import CommandResult

#: (channel id, wire type name, value) — one telemetry sample, as PUS-3 carries it
Sample = tuple[int, str, Any]


@dataclass(frozen=True, slots=True)
class Telecommand:
    """An accepted function call (TC[8,1], or released by the on-board schedule).

    ``opcode`` the dictionary opcode; ``args`` positional (wire type, value) pairs in the
    order of the command's arguments; ``t_s`` when accepted (flight clock, s); ``ref`` an
    opaque token the link needs to report completion.
    """

    opcode: int
    args: tuple[tuple[str, Any], ...]
    t_s: float
    ref: Any = None


@dataclass(frozen=True, slots=True)
class LinkRejection:
    """A telecommand the link refused: ``reason`` (e.g. "bad_tag", "not_armed"),
    ``detail`` for the operator, ``t_s`` when; ``reported``: within the link's rejection
    budget (reported on the downlink; beyond it a rejection is only counted)."""

    reason: str
    detail: str
    t_s: float
    reported: bool = True


@dataclass(frozen=True, slots=True)
class CrosslinkMessage:
    """A message another module broadcast: ``source`` its module id, ``sent_t_s`` its
    time stamp (sender's clock), ``t_s`` when received here, ``samples`` its content."""

    source: int
    sent_t_s: float
    t_s: float
    samples: tuple[Sample, ...]


@dataclass(frozen=True, slots=True)
class LinkNotice:
    """A security-relevant change of the link for an event: ``kind`` (e.g.
    "resync_required", "rekeyed", "sequence_warning", "state_restored"), plain ``detail``
    values, ``t_s`` when."""

    kind: str
    detail: dict[str, Any]
    t_s: float


@dataclass(slots=True)
class LinkInbox:
    """What one ``poll`` brought in, oldest first."""

    commands: list[Telecommand] = field(default_factory=list)
    rejections: list[LinkRejection] = field(default_factory=list)
    crosslink: list[CrosslinkMessage] = field(default_factory=list)
    notices: list[LinkNotice] = field(default_factory=list)


class PacketLink(Protocol):
    """The module's end of the ground and crosslink (see module docstring)."""

    def poll(self, now_s: float) -> LinkInbox:
        """Everything received since the last poll (never waits)."""
        ...

    def send_housekeeping(
        self, t_s: float, samples: Sequence[Sample], structure_id: int = 0
    ) -> CommandResult:
        """A housekeeping report (PUS TM[3,25]) of id-tagged samples (a tagged structure
        id, >= 0xC0: crosslink, map parts) to the ground."""
        ...

    def send_structure(
        self, t_s: float, structure_id: int, valid_mask: int, values: Sequence[tuple[str, Any]]
    ) -> CommandResult:
        """A housekeeping report (PUS TM[3,25]) of a declared structure: ``values``
        ((declared wire type, value), in the structure's order) without type codes;
        bit i of ``valid_mask`` set when parameter i has been written."""
        ...

    def send_event(
        self, t_s: float, event_id: int, args: Sequence[tuple[str, Any]], severity: int
    ) -> CommandResult:
        """An event report (PUS TM[5,severity], severity 1..4) to the ground; ``args``
        as (declared wire type, value), in the order of the event's parameters."""
        ...

    def send_completion(
        self, t_s: float, command: Telecommand, ok: bool, detail: str = ""
    ) -> CommandResult:
        """Completion success / failure (PUS TM[1,7] / TM[1,8]) of ``command``."""
        ...

    def send_crosslink(self, t_s: float, samples: Sequence[Sample]) -> CommandResult:
        """Broadcast a message to the other modules (the ground hears it too)."""
        ...

    def set_beacon(self, enabled: bool, period_s: float, payload: bytes) -> CommandResult:
        """Radio beacon mode (the radio repeats ``payload`` every ``period_s``)."""
        ...

    def counters(self) -> dict[str, int]:
        """Link counters: packets sent, received, rejected by reason, crosslink in/out."""
        ...


class StateStore(Protocol):
    """Small persistent state that survives restarts and power loss (written atomically;
    ``drivers.ccsds.link_state.JsonSlotStore``): ``load()`` the last saved mapping or
    None (never raises for bad content), ``save(data)`` durably or OSError."""

    def load(self) -> dict[str, Any] | None: ...

    def save(self, data: dict[str, Any]) -> None: ...
