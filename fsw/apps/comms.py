"""Comms: command uplink, housekeeping and event downlink, crosslink reception.

Each step (``poll``) takes what the packet link (``hal.packet_link.PacketLink``) brought:

* accepted telecommands go to ``core.command`` (opcode + arguments matched by position to
  the command's declared arguments); the outcome is reported as PUS completion
  success/failure;
* rejections of the link's acceptor (bad tag, replay, not armed, …) become
  ``TC_REJECTED`` events and per-reason counters;
* crosslink messages from the other modules are published on the bus topic
  ``comms.crosslink`` for the swarm app.

Housekeeping (PUS TM[3,25]) every ``HK_PERIOD_S``: every channel written since the last
report (records as JSON text, as the ground dictionary reads them), split into packets
of at most ``HK_MAX_SAMPLES``.
Events at or above ``EVENT_MIN_SEVERITY`` are queued by a listener and sent as PUS
TM[5,x] (at most ``EVENTS_PER_STEP`` per step; overflow counted).
"""

from __future__ import annotations

import json
import math
from collections import Counter, deque
from typing import Any

from fsw.apps.topics import CROSSLINK_TOPIC
from fsw.core.commands import CommandArgs, NoArgs, command
from fsw.core.component import Component
from fsw.core.events import EventRecord, EventSpec, Severity
from fsw.core.executive import FlightCore
from fsw.core.parameters import ParameterSpec
from fsw.core.telemetry import Channel, TelemetrySpec, TlmType
from hal.packet_link import CrosslinkMessage, PacketLink

_WIRE = {TlmType.F64: "f64", TlmType.I64: "i64", TlmType.U64: "u64", TlmType.BOOL: "bool"}
#: core severity -> PUS service-5 subtype (1 info, 2 low, 3 medium, 4 high)
_PUS_SEVERITY = {
    Severity.DEBUG: 1, Severity.INFO: 1, Severity.WARNING: 2, Severity.ERROR: 3,
    Severity.FATAL: 4,
}  # fmt: skip


def wire_value(channel: Channel) -> tuple[str, Any] | None:
    """(wire type, value) of a channel's latest value, or None if it does not go in HK."""
    value = channel.value
    if value is None:
        return None
    kind = channel.spec.type
    if kind is TlmType.STR:
        return "str", str(value)[:200]
    if kind is TlmType.RECORD:  # JSON text, as the ground dictionary reads records
        text = json.dumps(value, separators=(",", ":"), default=str)
        return ("str", text) if len(text) <= 400 else None
    wire = _WIRE.get(kind)
    if wire is None:
        return None
    if wire == "f64":
        return wire, float(value)
    if wire == "bool":
        return wire, bool(value)
    if wire == "u64" and not 0 <= int(value) < 2**64:
        return None
    return wire, int(value)


def event_args(record: EventRecord, fields: tuple[str, ...] = ()) -> list[tuple[str, Any]]:
    """Typed event arguments for the wire, in the order of the format's ``fields`` (what
    the ground formats with), then any others."""
    names = [f for f in fields if f in record.args]
    names += [k for k in record.args if k not in names]
    out: list[tuple[str, Any]] = []
    for value in (record.args[k] for k in names):
        if isinstance(value, bool):
            out.append(("bool", value))
        elif isinstance(value, int) and -(2**63) <= value < 2**63:
            out.append(("i64", value))
        elif isinstance(value, float):
            out.append(("f64", value))
        else:
            out.append(("str", str(value)[:200]))
    return out


class Comms(Component):
    """Uplink, downlink and crosslink reception of one module."""

    NAME = "comms"
    ID = 0x23
    DESCRIPTION = "telecommand execution, housekeeping and event downlink, crosslink"

    HK_PERIOD_S = ParameterSpec(1, 1.0, ge=0.0, le=3600.0, units="s")
    HK_MAX_SAMPLES = ParameterSpec(2, 40, ge=1, le=200, description="samples per HK packet")
    EVENT_MIN_SEVERITY = ParameterSpec(3, 1, ge=0, le=4, description="core Severity value")
    EVENTS_PER_STEP = ParameterSpec(4, 8, ge=1, le=100)
    DOWNLINK = ParameterSpec(5, True, description="send housekeeping and events")

    TC_EXECUTED = TelemetrySpec(1, TlmType.U64, "", "telecommands executed")
    TC_FAILED = TelemetrySpec(2, TlmType.U64, "", "telecommands that failed")
    TC_REJECTED_COUNT = TelemetrySpec(3, TlmType.U64, "", "telecommands rejected by the link")
    HK_SENT = TelemetrySpec(4, TlmType.U64, "", "housekeeping packets sent")
    EVENTS_SENT = TelemetrySpec(5, TlmType.U64, "", "event packets sent")
    EVENTS_DROPPED = TelemetrySpec(6, TlmType.U64, "", "events not downlinked (queue full)")
    CROSSLINK_RX = TelemetrySpec(7, TlmType.U64, "", "crosslink messages received")
    REJECTIONS = TelemetrySpec(8, TlmType.RECORD, "", "rejections by reason")
    TX_FAILED = TelemetrySpec(9, TlmType.U64, "", "packets the radio refused")

    TC_REJECTED = EventSpec(1, Severity.WARNING, "telecommand rejected ({reason}): {detail}")
    TC_UNKNOWN = EventSpec(2, Severity.WARNING, "telecommand opcode {opcode} is not known")

    def __init__(self, core: FlightCore, link: PacketLink | None) -> None:
        super().__init__(core.services)
        self.core = core
        self.link = link
        self.executed = self.failed = self.rejected = 0
        self.hk_sent = self.events_sent = self.events_dropped = self.tx_failed = 0
        self.crosslink_rx = 0
        self.rejections: Counter[str] = Counter()
        self._tm_events: deque[EventRecord] = deque(maxlen=64)
        self._last_hk = -math.inf
        self._hk_seq: dict[int, int] = {}
        self._crosslink = core.bus.topic(CROSSLINK_TOPIC, CrosslinkMessage)
        self._fields: dict[int, tuple[str, ...]] = {}
        core.events.subscribe(self._on_event)

    def _on_event(self, record: EventRecord) -> None:
        if record.severity < self.param(self.EVENT_MIN_SEVERITY):
            return
        if len(self._tm_events) == self._tm_events.maxlen:
            self.events_dropped += 1
        self._tm_events.append(record)

    @command(1, NoArgs)
    def send_housekeeping(self, args: CommandArgs) -> str:
        """Send a full housekeeping report at the next step (every channel)."""
        self._hk_seq.clear()
        self._last_hk = -math.inf
        return "housekeeping requested"

    def _event_fields(self, event_id: int) -> tuple[str, ...]:
        """Format fields of event ``event_id`` (from the registered components)."""
        if event_id not in self._fields:
            for comp in self.core.components:
                for spec in comp.EVENTS.values():
                    self._fields[comp.gid(spec)] = spec.fields
        return self._fields.get(event_id, ())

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
        names = list(entry.spec.args.model_fields)
        values = [v for _, v in tc.args]
        if len(values) > len(names):
            args: Any = {f"arg{i}": v for i, v in enumerate(values)}  # rejected, names all
        else:
            args = dict(zip(names, values, strict=False))
        response = self.core.command(tc.opcode, args)
        if response.ok:
            self.executed += 1
        else:
            self.failed += 1
        self.set_tlm(self.TC_EXECUTED, self.executed)
        self.set_tlm(self.TC_FAILED, self.failed)
        self._ok(self.link.send_completion(now, tc, response.ok, response.message))

    def housekeeping(self, now: float, full: bool = False) -> int:
        """Send the channels written since the last report; returns packets sent."""
        assert self.link is not None
        samples = []
        sent = self._hk_seq
        for ch in self.core.telemetry:
            if ch.value is None:  # never written: ``wire_value`` gives None
                continue
            if not full and sent.get(ch.channel_id) == ch.seq:
                continue
            wv = wire_value(ch)
            if wv is None:
                continue
            sent[ch.channel_id] = ch.seq
            samples.append((ch.channel_id, wv[0], wv[1]))
        size = self.param(self.HK_MAX_SAMPLES)
        packets = 0
        for i in range(0, len(samples), size):
            self._ok(self.link.send_housekeeping(now, samples[i : i + size]))
            packets += 1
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
        for rej in inbox.rejections:
            self.rejected += 1
            self.rejections[rej.reason] += 1
            self.emit(self.TC_REJECTED, reason=rej.reason, detail=rej.detail[:160])
            self.set_tlm(self.TC_REJECTED_COUNT, self.rejected)
            self.set_tlm(self.REJECTIONS, dict(self.rejections))
        if inbox.crosslink:
            for msg in inbox.crosslink:
                self.core.bus.publish(self._crosslink, msg)
            self.crosslink_rx += len(inbox.crosslink)
            self.set_tlm(self.CROSSLINK_RX, self.crosslink_rx)
        if not self.param(self.DOWNLINK):
            self._tm_events.clear()
            return
        n = 0
        limit = self.param(self.EVENTS_PER_STEP)
        while self._tm_events and n < limit:
            r = self._tm_events.popleft()
            self._ok(
                self.link.send_event(
                    r.t_ns * 1e-9,
                    r.event_id,
                    event_args(r, self._event_fields(r.event_id)),
                    _PUS_SEVERITY[r.severity],
                )
            )
            n += 1
        if n:
            self.events_sent += n
            self.set_tlm(self.EVENTS_SENT, self.events_sent)
            self.set_tlm(self.EVENTS_DROPPED, self.events_dropped)
        if now - self._last_hk >= self.param(self.HK_PERIOD_S):
            self._last_hk = now
            self.housekeeping(now)
