"""Swarm coordination: heartbeats over the crosslink and a leaderless agreement.

Each module broadcasts a heartbeat every ``HEARTBEAT_PERIOD_S`` (and at once when its
proposal changes): its phase, the phase it is ready to enter (``propose``), a counter.
A peer is *alive* while its last heartbeat is younger than ``TIMEOUT_S``; a silent peer
is dropped (``PEER_LOST``) and re-admitted when heard again (``PEER_BACK``); a peer in
SAFE does not take part. ``agreed(target)`` is true when this module proposes
``target`` and every alive peer either proposes it too or is already at or past it in
the mission sequence — so the swarm moves together, the loss of a module delays a
transition by at most ``TIMEOUT_S``, and there is no master. Before ``STARTUP_S`` has
passed since boot nothing is agreed (every live peer has been heard by then).
The rule uses only received messages and the clock, so it is deterministic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fsw.apps.topics import CROSSLINK_TOPIC
from fsw.core.commands import NoArgs, command
from fsw.core.component import Component
from fsw.core.events import EventSpec, Severity
from fsw.core.executive import FlightCore
from fsw.core.modes import SEQUENCE, Mode
from fsw.core.parameters import ParameterSpec
from fsw.core.telemetry import TelemetrySpec, TlmType
from hal.packet_link import CrosslinkMessage, PacketLink

#: wire code of each mode (index in this tuple) and "no proposal"
MODE_CODES: tuple[Mode, ...] = tuple(Mode)
NO_PROPOSAL = 255


@dataclass(slots=True)
class Peer:
    """What this module knows of another one."""

    module: int
    phase: Mode
    ready_for: Mode | None
    heard_t_s: float
    seq: int
    alive: bool = True


def _rank(mode: Mode) -> int:
    return SEQUENCE.index(mode) if mode in SEQUENCE else -1


class Swarm(Component):
    """Heartbeats and phase agreement (see module docstring)."""

    NAME = "swarm"
    ID = 0x27
    DESCRIPTION = "crosslink heartbeats, leaderless phase agreement tolerant to module loss"

    HEARTBEAT_PERIOD_S = ParameterSpec(1, 1.0, ge=0.05, le=600.0, units="s")
    TIMEOUT_S = ParameterSpec(2, 5.0, ge=0.1, le=3600.0, units="s")
    STARTUP_S = ParameterSpec(3, 5.0, ge=0.0, le=3600.0, units="s")
    ENABLED = ParameterSpec(4, True, description="coordinate with the swarm (else agree alone)")

    PHASE = TelemetrySpec(1, TlmType.U64, "", "heartbeat: phase code (index in Mode)")
    READY_FOR = TelemetrySpec(2, TlmType.U64, "", "heartbeat: proposed phase code (255 none)")
    HB_SEQ = TelemetrySpec(3, TlmType.U64, "", "heartbeat counter")
    PEERS_ALIVE = TelemetrySpec(4, TlmType.U64, "", "peers heard within the timeout")
    AGREED = TelemetrySpec(5, TlmType.STR, "", "last phase the swarm agreed on")
    HEARTBEATS_RX = TelemetrySpec(6, TlmType.U64, "", "heartbeats received")

    PEER_LOST = EventSpec(1, Severity.WARNING, "module {module} silent for {age:.1f} s: dropped")
    PEER_BACK = EventSpec(2, Severity.INFO, "module {module} heard again")
    AGREEMENT = EventSpec(3, Severity.INFO, "swarm agrees on {phase} (peers {peers})")
    BAD_HEARTBEAT = EventSpec(4, Severity.WARNING, "bad heartbeat from module {module}: {why}")

    def __init__(self, core: FlightCore, link: PacketLink | None) -> None:
        super().__init__(core.services)
        self.core = core
        self.link = link
        self.module = core.config.module_id
        self.peers: dict[int, Peer] = {}
        self.proposal: Mode | None = None
        self.seq = 0
        self.rx = 0
        self._boot_s: float | None = None
        self._last_hb = -math.inf
        self._send_now = False
        self._last_agreed: Mode | None = None
        self._inbox = core.bus.subscribe(core.bus.topic(CROSSLINK_TOPIC, CrosslinkMessage), 64)
        g = self.gid
        self._ids = (g(self.PHASE), g(self.READY_FOR), g(self.HB_SEQ))

    # ---------------------------------------------------------------- API for the sequencer
    def propose(self, target: Mode | None) -> None:
        """This module is ready to enter ``target`` (None: no proposal)."""
        if target is not self.proposal:
            self.proposal = target
            self._send_now = True

    def alive_peers(self) -> list[Peer]:
        """Peers heard within the timeout and not in SAFE, by module id."""
        return [p for _, p in sorted(self.peers.items()) if p.alive and p.phase is not Mode.SAFE]

    def agreed(self, target: Mode) -> bool:
        """Whether the swarm agrees on entering ``target`` (see module docstring)."""
        if not self.param(self.ENABLED):
            return self.proposal is target
        if self.proposal is not target or self._boot_s is None:
            return False
        if self.clock.now_ns() * 1e-9 - self._boot_s < self.param(self.STARTUP_S):
            return False
        rank = _rank(target)
        peers = self.alive_peers()
        ok = all(p.ready_for is target or _rank(p.phase) >= rank for p in peers)
        if ok and self._last_agreed is not target:
            self._last_agreed = target
            self.set_tlm(self.AGREED, target.value)
            self.emit(self.AGREEMENT, phase=target.value, peers=[p.module for p in peers])
        return ok

    @command(1, NoArgs)
    def forget_peers(self, args: NoArgs) -> str:
        """Drop every peer (they are re-admitted by their next heartbeat)."""
        self.peers.clear()
        return "peers forgotten"

    # ---------------------------------------------------------------- receive
    def receive(self, msg: CrosslinkMessage) -> None:
        """Take one crosslink message (heartbeat) into the peer table."""
        if msg.source == self.module:
            return
        values = {cid: v for cid, _, v in msg.samples}
        try:
            code, ready, seq = (int(values[i]) for i in self._ids)
            if not 0 <= code < len(MODE_CODES):
                raise ValueError(f"phase code {code} outside 0..{len(MODE_CODES) - 1}")
            if ready != NO_PROPOSAL and not 0 <= ready < len(MODE_CODES):
                raise ValueError(f"proposal code {ready} outside 0..{len(MODE_CODES) - 1}")
            phase = MODE_CODES[code]
            ready_for = None if ready == NO_PROPOSAL else MODE_CODES[ready]
        except (KeyError, TypeError, ValueError, OverflowError) as error:
            self.emit(self.BAD_HEARTBEAT, module=msg.source, why=repr(error)[:80])
            return
        self.rx += 1
        peer = self.peers.get(msg.source)
        if peer is None:
            self.peers[msg.source] = Peer(msg.source, phase, ready_for, msg.t_s, seq)
            return
        if not peer.alive:
            self.emit(self.PEER_BACK, module=msg.source)
        peer.phase, peer.ready_for, peer.heard_t_s, peer.seq = phase, ready_for, msg.t_s, seq
        peer.alive = True

    def heartbeat_samples(self) -> list[tuple[int, str, int]]:
        """The heartbeat's content."""
        mode = self.core.modes.mode
        ready = NO_PROPOSAL if self.proposal is None else MODE_CODES.index(self.proposal)
        return [
            (self._ids[0], "u8", MODE_CODES.index(mode)),
            (self._ids[1], "u8", ready),
            (self._ids[2], "u32", self.seq),
        ]

    # ---------------------------------------------------------------- the task
    def step(self) -> None:
        """Take heartbeats, age peers, send ours when due."""
        now = self.clock.now_ns() * 1e-9
        if self._boot_s is None:
            self._boot_s = now
        for msg in self._inbox.drain():
            self.receive(msg)
        timeout = self.param(self.TIMEOUT_S)
        for peer in self.peers.values():
            if peer.alive and now - peer.heard_t_s > timeout:
                peer.alive = False
                self.emit(self.PEER_LOST, module=peer.module, age=now - peer.heard_t_s)
        if self._send_now or now - self._last_hb >= self.param(self.HEARTBEAT_PERIOD_S):
            self._send_now = False
            self._last_hb = now
            self.seq = (self.seq + 1) % 2**32
            samples = self.heartbeat_samples()
            self.set_tlm(self.PHASE, samples[0][2])
            self.set_tlm(self.READY_FOR, samples[1][2])
            self.set_tlm(self.HB_SEQ, self.seq)
            self.set_tlm(self.PEERS_ALIVE, len(self.alive_peers()))
            if self.link is not None:
                self.link.send_crosslink(now, samples)
