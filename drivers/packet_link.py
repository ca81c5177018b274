"""``hal.packet_link.PacketLink`` over the UHF radio driver and the CCSDS/PUS layer.

Receive path (``poll``): every packet the radio got over the air is either

* a telecommand (CCSDS packet type bit set): ``TelecommandAcceptor.accept`` checks tag,
  destination, anti-replay and arm-before-execute; an acceptance report TM[1,1] or
  TM[1,2] goes back at once (``TelemetrySource.acceptance``). Accepted TC[8,1] become
  :class:`~hal.packet_link.Telecommand`; TC[8,200] (arm) is only acknowledged; TC[11,x]
  go into the on-board :class:`~drivers.ccsds.TimeBasedSchedule`, whose due activities
  are released as telecommands by later polls; TC[17,1] is answered with TM[17,2].
  Rejections become :class:`~hal.packet_link.LinkRejection`;
* a telemetry packet from another module (its APID) with structure id
  :data:`CROSSLINK_SID`: a :class:`~hal.packet_link.CrosslinkMessage` (the ground
  archives it as housekeeping too, so the swarm's heartbeats are visible on the ground);
* anything else (our own echo, other telemetry, garbage): counted and dropped.

Every module hears every other module's downlink, so most packets heard are dropped: the
APID, service, subtype and structure id are first read straight from the header bytes
(:func:`~drivers.ccsds.packets.peek_tm`), and only a packet that could be a peer's
crosslink report is fully parsed (CRC, time code) and decoded; what is kept is exactly
what a full parse of every packet would keep. A packet dropped on its header is counted
by that reason (``rx_own_or_idle``, ``rx_other_telemetry``) without its CRC checked, as
nothing of it is used; ``rx_undecodable`` counts the packets that needed a full parse and
failed it (and packets too short or not claiming a PUS TM header at all).

Crosslink packets are authenticated by the swarm app (``fsw.apps.swarm``: an HMAC tag
under the swarm key and a per-sender sequence number inside the heartbeat), not here.
Send path: TM packets of this module's APID, one per radio packet (the radio driver
KISS-frames them with the SMACK CRC, ``drivers.kiss``); the radio's beacon as a beacon
space packet of its own APID (``drivers.ccsds.beacon``).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from drivers.ccsds import pus
from drivers.ccsds.auth import Accepted, TelecommandAcceptor
from drivers.ccsds.beacon import build_beacon
from drivers.ccsds.errors import DecodeError
from drivers.ccsds.link_state import LinkStateStore
from drivers.ccsds.packets import (
    MAX_APID,
    TM_SOURCE_DATA_OFFSET,
    TcPacket,
    module_apid,
    parse_tm,
    peek_tm,
)
from drivers.ccsds.schedule import TimeBasedSchedule
from drivers.ccsds.source import TelemetrySource
from hal.devices.radio import UhfRadio
from hal.health import CommandResult, Fault
from hal.packet_link import (
    CrosslinkMessage,
    LinkInbox,
    LinkNotice,
    LinkRejection,
    Sample,
    Telecommand,
)

#: TM[3,25] structure id of crosslink (swarm) messages
CROSSLINK_SID = 0xC0
#: largest packet the radio takes (drivers.protocols.radio.MAX_PACKET)
MAX_PACKET = 1024


@dataclass(frozen=True, slots=True)
class LinkSecurity:
    """Where the anti-replay state persists (``state_path``; None: memory only) and the
    opcodes of the link's own resync and re-key commands (``drivers.ccsds.auth``)."""

    state_path: str | None = None
    resync_opcode: int | None = None
    rekey_opcode: int | None = None
    #: TM[1,2] rejection reports per second on the downlink (token bucket) and the burst
    rejection_reports_per_s: float = 1.0
    rejection_burst: int = 4


class TokenBucket:
    """``rate_per_s`` tokens a second, at most ``burst`` banked; ``take(now_s)`` spends one
    if there is one. Time from the caller's clock, so the budget is exact in SITL."""

    __slots__ = ("_last", "_tokens", "burst", "rate_per_s")

    def __init__(self, rate_per_s: float, burst: int) -> None:
        if not rate_per_s > 0 or burst < 1:
            raise ValueError(f"rate {rate_per_s}/s, burst {burst}: expected > 0 and >= 1")
        self.rate_per_s, self.burst = rate_per_s, burst
        self._tokens = float(burst)
        self._last: float | None = None

    def take(self, now_s: float) -> bool:
        if self._last is not None and now_s > self._last:
            self._tokens = min(self.burst, self._tokens + (now_s - self._last) * self.rate_per_s)
        if self._last is None or now_s > self._last:
            self._last = now_s
        if self._tokens >= 1.0:
            self._tokens -= 1.0
            return True
        return False


class RadioPacketLink:
    """The module's packet link (see module docstring).

    ``radio``: a ``hal.devices.UhfRadio`` (the UHF radio driver); ``module``: this module's
    id; ``key``: its HMAC key; ``critical_opcodes``: opcodes that need an arm first;
    ``peers``: module ids whose crosslink is accepted (default: any other module APID);
    ``security``: state persistence, link command opcodes and the TM[1,2] budget
    (:class:`LinkSecurity`; rejection reports beyond the budget are counted in
    ``rejection_reports_suppressed``, never sent).
    """

    def __init__(
        self,
        radio: UhfRadio,
        module: int,
        key: bytes,
        critical_opcodes: Iterable[int] = (),
        arm_window_s: float = 30.0,
        peers: Iterable[int] | None = None,
        security: LinkSecurity | None = None,
    ) -> None:
        self.radio = radio
        self.module = module
        sec = security or LinkSecurity()
        self.acceptor = TelecommandAcceptor(
            module,
            key,
            frozenset(critical_opcodes),
            arm_window_s=arm_window_s,
            store=None if sec.state_path is None else LinkStateStore(sec.state_path),
            resync_opcode=sec.resync_opcode,
            rekey_opcode=sec.rekey_opcode,
        )
        self.source = TelemetrySource(module)
        self.schedule = TimeBasedSchedule()
        self._reports = TokenBucket(sec.rejection_reports_per_s, sec.rejection_burst)
        self._apid = module_apid(module)
        self._peer_apids = (
            None if peers is None else {module_apid(p): p for p in peers if p != module}
        )
        self._counts: Counter[str] = Counter()

    # ------------------------------------------------------------------ receive
    def poll(self, now_s: float) -> LinkInbox:
        """Everything received since the last poll, plus scheduled commands now due."""
        inbox = LinkInbox()
        for rx in self.radio.receive_packets():
            data = rx.data
            self._counts["rx_packets"] += 1
            if len(data) >= 6 and data[0] & 0x10:
                self._telecommand(data, now_s, inbox)
            else:
                self._telemetry(data, now_s, inbox)
        notices = self.acceptor.notices
        if notices:
            inbox.notices.extend(LinkNotice(kind, detail, now_s) for kind, detail in notices)
            notices.clear()
        if len(self.schedule):
            for released in self.schedule.due(now_s):
                cmd = released.command
                if isinstance(cmd, pus.FunctionCall):
                    inbox.commands.append(
                        Telecommand(cmd.opcode, tuple(cmd.args), now_s, released.tc)
                    )
                    self._counts["scheduled_released"] += 1
        return inbox

    def _telecommand(self, data: bytes, now_s: float, inbox: LinkInbox) -> None:
        result = self.acceptor.accept(data, now_s)
        accepted = isinstance(result, Accepted)
        within_budget = accepted or self._reports.take(now_s)
        report = self.source.acceptance(now_s, result) if within_budget else None
        if report is not None:
            self._send(report)
        if not isinstance(result, Accepted):
            self._counts[f"rejected_{result.reason.value}"] += 1
            if not within_budget:
                self._counts["rejection_reports_suppressed"] += 1
            inbox.rejections.append(
                LinkRejection(result.reason.value, result.detail, now_s, within_budget)
            )
            return
        cmd = result.command
        self._counts["tc_accepted"] += 1
        if isinstance(cmd, pus.FunctionCall):
            inbox.commands.append(Telecommand(cmd.opcode, tuple(cmd.args), now_s, result.packet))
        elif isinstance(cmd, pus.Ping):
            self._send(self.source.ping_reply(now_s))
        elif isinstance(cmd, pus.ScheduleInsert | pus.ScheduleControl):
            try:
                self.schedule.apply(cmd, now_s)
            except ValueError as error:
                self._counts["schedule_refused"] += 1
                inbox.rejections.append(LinkRejection("schedule_refused", str(error), now_s))
                self._completion(now_s, result.packet, False, str(error))
            else:
                self._completion(now_s, result.packet, True)
        # ArmRequest: the acceptor holds the arm; TM[1,1] was the answer

    def _telemetry(self, data: bytes, now_s: float, inbox: LinkInbox) -> None:
        head = peek_tm(data)
        if head is not None:
            apid, service, subtype = head
            if apid == self._apid:
                self._counts["rx_own_or_idle"] += 1
                return
            if apid <= MAX_APID and (
                self._source_module(apid) is None
                or service != 3
                or subtype != pus.HK_REPORT
                or len(data) < TM_SOURCE_DATA_OFFSET + 2
                or ((data[TM_SOURCE_DATA_OFFSET] << 8) | data[TM_SOURCE_DATA_OFFSET + 1])
                != CROSSLINK_SID
            ):
                self._counts["rx_other_telemetry"] += 1
                return
        try:
            tm = parse_tm(data)
        except DecodeError:
            self._counts["rx_undecodable"] += 1
            return
        if tm.apid == self._apid or tm.apid > MAX_APID:
            self._counts["rx_own_or_idle"] += 1
            return
        source = self._source_module(tm.apid)
        if source is None or (tm.service, tm.subtype) != (3, pus.HK_REPORT):
            self._counts["rx_other_telemetry"] += 1
            return
        try:
            report = pus.decode_tm_payload(tm)
        except DecodeError:
            self._counts["rx_undecodable"] += 1
            return
        if not isinstance(report, pus.HousekeepingReport) or report.structure_id != CROSSLINK_SID:
            self._counts["rx_other_telemetry"] += 1
            return
        self._counts["crosslink_rx"] += 1
        inbox.crosslink.append(CrosslinkMessage(source, tm.t_s, now_s, tuple(report.samples)))

    def _source_module(self, apid: int) -> int | None:
        if self._peer_apids is not None:
            return self._peer_apids.get(apid)
        return apid if 1 <= apid <= MAX_APID else None  # module m has APID m

    # ------------------------------------------------------------------ send
    def _send(self, packet: bytes) -> CommandResult:
        if len(packet) > MAX_PACKET:
            self._counts["tx_too_long"] += 1
            return CommandResult(
                False, 0.0, Fault.REJECTED, f"packet of {len(packet)} B > {MAX_PACKET} B"
            )
        result = self.radio.send_packet(packet)
        self._counts["tx_packets" if result.ok else "tx_failed"] += 1
        return result

    def send_housekeeping(
        self, t_s: float, samples: Sequence[Sample], structure_id: int = 0
    ) -> CommandResult:
        """TM[3,25] of a tagged structure (crosslink, map parts)."""
        return self._send(self.source.housekeeping(t_s, samples, structure_id))

    def send_structure(
        self, t_s: float, structure_id: int, valid_mask: int, values: Sequence[tuple[str, Any]]
    ) -> CommandResult:
        """TM[3,25] of a declared structure (``pus.encode_structure``)."""
        return self._send(self.source.structure(t_s, structure_id, valid_mask, values))

    def send_event(
        self, t_s: float, event_id: int, args: Sequence[tuple[str, Any]], severity: int
    ) -> CommandResult:
        """TM[5,severity]."""
        return self._send(self.source.event(t_s, event_id, args, pus.Severity(severity)))

    def _completion(self, t_s: float, tc: TcPacket, ok: bool, detail: str = "") -> CommandResult:
        if ok:
            return self._send(
                self.source.verification(t_s, pus.Verification.COMPLETION_SUCCESS, tc)
            )
        return self._send(
            self.source.verification(
                t_s, pus.Verification.COMPLETION_FAILURE, tc, 0x100, [("str", detail[:200])]
            )
        )

    def send_completion(
        self, t_s: float, command: Telecommand, ok: bool, detail: str = ""
    ) -> CommandResult:
        """TM[1,7] / TM[1,8] (failure code 0x100 = execution failed, detail as str)."""
        if not isinstance(command.ref, TcPacket):
            return CommandResult(False, t_s, Fault.REJECTED, "command has no TC reference")
        return self._completion(t_s, command.ref, ok, detail)

    def send_crosslink(self, t_s: float, samples: Sequence[Sample]) -> CommandResult:
        """TM[3,25] with structure id :data:`CROSSLINK_SID`."""
        self._counts["crosslink_tx"] += 1
        return self.send_housekeeping(t_s, samples, CROSSLINK_SID)

    def set_beacon(self, enabled: bool, period_s: float, payload: bytes) -> CommandResult:
        """Radio beacon mode: the radio repeats ``payload`` (printable ASCII) wrapped in a
        beacon space packet of this module's beacon APID (``drivers.ccsds.beacon``), so the
        downlink stays a stream of space packets."""
        try:
            packet = build_beacon(self.module, payload)
        except ValueError as error:
            return CommandResult(False, 0.0, Fault.REJECTED, str(error))
        return self.radio.set_beacon(enabled, period_s, packet)

    def counters(self) -> dict[str, int]:
        """Link counters (and the acceptor's per-reason counts)."""
        out = dict(self._counts)
        out.update({f"acceptor_{k}": v for k, v in self.acceptor.counters_dict().items()})
        return out
