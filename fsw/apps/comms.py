"""Comms: command uplink, housekeeping and event downlink, crosslink reception.

Each step (``poll``) takes what the packet link (``hal.packet_link.PacketLink``) brought:

* accepted telecommands go to ``core.command`` (opcode + arguments matched by position to
  the command's declared arguments); the outcome is reported as PUS completion
  success/failure;
* rejections of the link's acceptor (bad tag, replay, not armed, …) are counted by
  reason; those within the link's rejection budget (the same budget as its TM[1,2]
  reports) become ``TC_REJECTED`` events, the rest only raise ``REJECTIONS_SUPPRESSED``;
* the link's security notices (state restored, resync required with this boot's nonce,
  resynchronised, re-keyed, sequence numbers running out) become events;
* crosslink messages from the other modules are published on the bus topic
  ``comms.crosslink`` for the swarm app.

Housekeeping (PUS TM[3,25]) every ``HK_PERIOD_S``: the structure (``fsw.core.housekeeping``:
SID = component id, every channel in declared order and wire type) of each component
with a channel written since its last report.
Events at or above ``EVENT_MIN_SEVERITY`` are queued by a listener and sent as PUS
TM[5,x] with their declared parameters (at most ``EVENTS_PER_STEP`` per step; overflow
counted). Security events (:data:`SECURITY_EVENTS`) have their own bounded queue
(``SECURITY_QUEUE``, at most ``SECURITY_EVENTS_PER_STEP`` a step), so a flood of junk
telecommands can neither push other events out nor take their downlink.

``RESYNC`` and ``REKEY`` are executed by the link's acceptor when it accepts them
(``drivers.ccsds.auth``; REKEY is critical): comms only reports their completion, and
neither runs from anywhere but the link.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from typing import Any

from fsw.apps.topics import CROSSLINK_TOPIC
from fsw.core.commands import Arg, CommandArgs, CommandError, NoArgs, command
from fsw.core.component import Component, global_id
from fsw.core.events import EventRecord, EventSpec, Severity
from fsw.core.executive import FlightCore
from fsw.core.housekeeping import Structure, build_structures, event_arg_types, event_wire_args
from fsw.core.parameters import ParameterSpec
from fsw.core.telemetry import TelemetrySpec, TlmType
from hal.packet_link import CrosslinkMessage, LinkNotice, PacketLink

#: ``component.NAME`` of the events that go through the security queue
SECURITY_EVENTS = frozenset(
    {
        "comms.TC_REJECTED", "comms.TC_UNKNOWN", "comms.REJECTIONS_SUPPRESSED",
        "comms.LINK_RESYNC_REQUIRED", "comms.LINK_RESYNCED", "comms.LINK_REKEYED",
        "comms.SEQUENCE_WARNING", "comms.LINK_STATE_RESTORED", "swarm.CROSSLINK_REJECTED",
    }
)  # fmt: skip
SECURITY_QUEUE = 32
#: core severity -> PUS service-5 subtype (1 info, 2 low, 3 medium, 4 high)
_PUS_SEVERITY = {
    Severity.DEBUG: 1, Severity.INFO: 1, Severity.WARNING: 2, Severity.ERROR: 3,
    Severity.FATAL: 4,
}  # fmt: skip


class ResyncArgs(CommandArgs):
    nonce: int = Arg(ge=0, le=2**63 - 1, description="this boot's nonce (LINK_RESYNC_REQUIRED)")


class RekeyArgs(CommandArgs):
    wrapped_key: str = Arg(description="drivers.ccsds.auth.wrap_key(old, new) as hex")


def link_opcodes() -> tuple[int, int]:
    """(resync, rekey) opcodes: the commands the link's acceptor executes itself."""
    return global_id(Comms.ID, 2), global_id(Comms.ID, 3)


class Comms(Component):
    """Uplink, downlink and crosslink reception of one module."""

    NAME = "comms"
    ID = 0x23
    DESCRIPTION = "telecommand execution, housekeeping and event downlink, crosslink"

    HK_PERIOD_S = ParameterSpec(1, 1.0, ge=0.0, le=3600.0, units="s")
    HK_MAX_SAMPLES = ParameterSpec(
        2, 40, ge=1, le=200, description="unused (one structure per packet)"
    )
    EVENT_MIN_SEVERITY = ParameterSpec(3, 1, ge=0, le=4, description="core Severity value")
    EVENTS_PER_STEP = ParameterSpec(4, 8, ge=1, le=100)
    DOWNLINK = ParameterSpec(5, True, description="send housekeeping and events")
    SECURITY_EVENTS_PER_STEP = ParameterSpec(6, 2, ge=1, le=100)

    TC_EXECUTED = TelemetrySpec(1, TlmType.U64, "", "telecommands executed")
    TC_FAILED = TelemetrySpec(2, TlmType.U64, "", "telecommands that failed")
    TC_REJECTED_COUNT = TelemetrySpec(3, TlmType.U64, "", "telecommands rejected by the link")
    HK_SENT = TelemetrySpec(4, TlmType.U64, "", "housekeeping packets sent")
    EVENTS_SENT = TelemetrySpec(5, TlmType.U64, "", "event packets sent")
    EVENTS_DROPPED = TelemetrySpec(6, TlmType.U64, "", "events not downlinked (queue full)")
    CROSSLINK_RX = TelemetrySpec(7, TlmType.U64, "", "crosslink messages received")
    REJECTIONS = TelemetrySpec(8, TlmType.RECORD, "", "rejections by reason")
    TX_FAILED = TelemetrySpec(9, TlmType.U64, "", "packets the radio refused")
    REJECTS_UNREPORTED = TelemetrySpec(
        10, TlmType.U64, "", "rejections beyond the budget: counted, no TM[1,2], no event"
    )
    SECURITY_DROPPED = TelemetrySpec(11, TlmType.U64, "", "security events not downlinked")
    LINK_LOCKED = TelemetrySpec(12, TlmType.BOOL, "", "link waits for RESYNC")

    TC_REJECTED = EventSpec(1, Severity.WARNING, "telecommand rejected ({reason}): {detail}")
    TC_UNKNOWN = EventSpec(2, Severity.WARNING, "telecommand opcode {opcode} is not known")
    REJECTIONS_SUPPRESSED = EventSpec(
        3, Severity.WARNING, "{count} rejections beyond the report budget (counted only)"
    )
    LINK_RESYNC_REQUIRED = EventSpec(
        4, Severity.WARNING,
        "link state lost ({why}): send comms.RESYNC nonce={nonce} (key epoch {key_epoch})",
    )  # fmt: skip
    LINK_RESYNCED = EventSpec(5, Severity.INFO, "link resynchronised at sequence {sequence}")
    LINK_REKEYED = EventSpec(6, Severity.WARNING, "link re-keyed: key epoch {key_epoch}")
    SEQUENCE_WARNING = EventSpec(
        7, Severity.WARNING, "sequence {sequence} is past half of {limit}: re-key the link"
    )
    LINK_STATE_RESTORED = EventSpec(
        8, Severity.INFO, "link state restored: key epoch {key_epoch}, highest {highest}"
    )

    def __init__(self, core: FlightCore, link: PacketLink | None) -> None:
        super().__init__(core.services)
        self.core = core
        self.link = link
        self.executed = self.failed = self.rejected = 0
        self.hk_sent = self.events_sent = self.events_dropped = self.tx_failed = 0
        self.crosslink_rx = 0
        self.rejections: Counter[str] = Counter()
        self._tm_events: deque[EventRecord] = deque(maxlen=64)
        self._sec_events: deque[EventRecord] = deque(maxlen=SECURITY_QUEUE)
        self.security_dropped = 0
        self.unreported = 0
        self._unreported_told = 0
        self.link_locked = False
        self._last_hk = -math.inf
        self._hk_full = False
        self._crosslink = core.bus.topic(CROSSLINK_TOPIC, CrosslinkMessage)
        self._fields: dict[int, tuple[tuple[str, ...], tuple[str, ...], str]] = {}
        self._structures: list[Structure] = []
        self._structures_of = 0  #: len(core.components) the structures were built for
        core.events.subscribe(self._on_event)

    def _on_event(self, record: EventRecord) -> None:
        if record.severity < self.param(self.EVENT_MIN_SEVERITY):
            return
        if f"{record.component}.{record.name}" in SECURITY_EVENTS:
            if len(self._sec_events) == self._sec_events.maxlen:
                self.security_dropped += 1
            self._sec_events.append(record)
            return
        if len(self._tm_events) == self._tm_events.maxlen:
            self.events_dropped += 1
        self._tm_events.append(record)

    @command(2, ResyncArgs)
    def resync(self, args: ResyncArgs) -> str:
        """Resynchronise the link after lost state (executed by the link's acceptor)."""
        raise CommandError("comms.RESYNC is executed by the link's acceptor, only over the link")

    @command(3, RekeyArgs, critical=True, irreversible=True)
    def rekey(self, args: RekeyArgs) -> str:
        """Replace the link key (executed by the link's acceptor; irreversible)."""
        raise CommandError("comms.REKEY is executed by the link's acceptor, only over the link")

    def _notice(self, notice: LinkNotice) -> None:
        d = notice.detail
        kind = notice.kind
        if kind == "resync_required":
            self.link_locked = True
            self.emit(self.LINK_RESYNC_REQUIRED, **d)
        elif kind == "resynced":
            self.link_locked = False
            self.emit(self.LINK_RESYNCED, **d)
        elif kind == "rekeyed":
            self.emit(self.LINK_REKEYED, **d)
        elif kind == "sequence_warning":
            self.emit(self.SEQUENCE_WARNING, **d)
        elif kind == "state_restored":
            self.emit(self.LINK_STATE_RESTORED, **d)
        self.set_tlm(self.LINK_LOCKED, self.link_locked)

    @command(1, NoArgs)
    def send_housekeeping(self, args: CommandArgs) -> str:
        """Send a full housekeeping report at the next step (every channel)."""
        self._hk_full = True
        self._last_hk = -math.inf
        return "housekeeping requested"

    def _event_args(self, record: EventRecord) -> list[tuple[str, Any]]:
        """The event's declared parameters as (wire type, value) (``fsw.core.housekeeping``)."""
        if record.event_id not in self._fields:
            for comp in self.core.components:
                for spec in comp.EVENTS.values():
                    types = event_arg_types(spec.format)
                    self._fields[comp.gid(spec)] = (spec.fields, types, spec.format)
        fields, types, fmt = self._fields.get(record.event_id, ((), (), ""))
        return event_wire_args(fields, types, record.args, fmt)

    def _ok(self, result: Any) -> None:
        if not result.ok:
            self.tx_failed += 1
            self.set_tlm(self.TX_FAILED, self.tx_failed)

    def _execute(self, now: float, tc: Any) -> None:
        assert self.link is not None
        try:
            entry = self.core.dispatcher.lookup(tc.opcode)
        except ValueError:
            self.failed += 1
            self.emit(self.TC_UNKNOWN, opcode=tc.opcode)
            self._ok(self.link.send_completion(now, tc, False, f"unknown opcode {tc.opcode}"))
            return
        if tc.opcode in link_opcodes():
            self.executed += 1  # done by the acceptor before it handed the command out
            self.set_tlm(self.TC_EXECUTED, self.executed)
            self._ok(self.link.send_completion(now, tc, True, f"{entry.spec.name} done"))
            return
        names = list(entry.spec.args.model_fields)
        values = [v for _, v in tc.args]
        if len(values) > len(names):
            args: Any = {f"arg{i}": v for i, v in enumerate(values)}  # rejected, names all
        else:
            args = dict(zip(names, values, strict=False))
        response = self.core.command(tc.opcode, args, authority="link")
        if response.ok:
            self.executed += 1
        else:
            self.failed += 1
        self.set_tlm(self.TC_EXECUTED, self.executed)
        self.set_tlm(self.TC_FAILED, self.failed)
        self._ok(self.link.send_completion(now, tc, response.ok, response.message))

    def _send_events(self, queue: deque[EventRecord], limit: int) -> int:
        """Downlink up to ``limit`` events of ``queue``, oldest first; returns how many."""
        assert self.link is not None
        n = 0
        while queue and n < limit:
            r = queue.popleft()
            self._ok(
                self.link.send_event(
                    r.t_ns * 1e-9,
                    r.event_id,
                    self._event_args(r),
                    _PUS_SEVERITY[r.severity],
                )
            )
            n += 1
        return n

    def housekeeping(self, now: float, full: bool = False) -> int:
        """Send the structure of each component with a channel written since its last
        report (every structure with ``full``); returns packets sent."""
        assert self.link is not None
        if self._structures_of != len(self.core.components):
            self._structures = build_structures(self.core.components, self.core.telemetry)
            self._structures_of = len(self.core.components)
        packets = 0
        for structure in self._structures:
            if not (full or self._hk_full or structure.changed()):
                continue
            mask, values = structure.pack()
            self._ok(self.link.send_structure(now, structure.sid, mask, values))
            packets += 1
        self._hk_full = False
        self.hk_sent += packets
        self.set_tlm(self.HK_SENT, self.hk_sent)
        return packets

    def step(self) -> None:
        """Poll the link; execute, count, forward; then downlink what is due."""
        if self.link is None:
            return
        now = self.clock.now_ns() * 1e-9
        inbox = self.link.poll(now)
        for tc in inbox.commands:
            self._execute(now, tc)
        for notice in inbox.notices:
            self._notice(notice)
        for rej in inbox.rejections:
            self.rejected += 1
            self.rejections[rej.reason] += 1
            if not rej.reported:
                self.unreported += 1
                continue
            if self.unreported > self._unreported_told:
                self.emit(self.REJECTIONS_SUPPRESSED, count=self.unreported - self._unreported_told)
                self._unreported_told = self.unreported
            self.emit(self.TC_REJECTED, reason=rej.reason, detail=rej.detail[:160])
        if inbox.rejections:
            self.set_tlm(self.TC_REJECTED_COUNT, self.rejected)
            self.set_tlm(self.REJECTIONS, dict(self.rejections))
            self.set_tlm(self.REJECTS_UNREPORTED, self.unreported)
        if inbox.crosslink:
            for msg in inbox.crosslink:
                self.core.bus.publish(self._crosslink, msg)
            self.crosslink_rx += len(inbox.crosslink)
            self.set_tlm(self.CROSSLINK_RX, self.crosslink_rx)
        if not self.param(self.DOWNLINK):
            self._tm_events.clear()
            self._sec_events.clear()
            return
        n = self._send_events(self._sec_events, self.param(self.SECURITY_EVENTS_PER_STEP))
        n += self._send_events(self._tm_events, self.param(self.EVENTS_PER_STEP))
        if n:
            self.events_sent += n
            self.set_tlm(self.EVENTS_SENT, self.events_sent)
            self.set_tlm(self.EVENTS_DROPPED, self.events_dropped)
            self.set_tlm(self.SECURITY_DROPPED, self.security_dropped)
        if now - self._last_hk >= self.param(self.HK_PERIOD_S):
            self._last_hk = now
            self.housekeeping(now)
