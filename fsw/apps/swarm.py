"""Swarm coordination: heartbeats over the crosslink and a leaderless agreement.

Each module broadcasts a heartbeat every ``HEARTBEAT_PERIOD_S`` (and at once when its
proposal changes): its phase, the phase it is ready to enter (``propose``), a counter,
and for the mapping crawl the map cell it goes to and the cells it has mapped
(``set_map_claim``; ``fsw.apps.crawl_planner`` splits the target on them, no master).
A peer is *alive* while its last heartbeat is younger than ``TIMEOUT_S``; a silent peer
is dropped (``PEER_LOST``) and re-admitted when heard again (``PEER_BACK``); a peer in
SAFE does not take part. ``agreed(target)`` is true when this module proposes
``target`` and every alive peer either proposes it too or is already at or past it in
the mission sequence — so the swarm moves together, the loss of a module delays a
transition by at most ``TIMEOUT_S``, and there is no master. Before ``STARTUP_S`` has
passed since boot nothing is agreed (every live peer has been heard by then).
The rule uses only received messages and the clock, so it is deterministic.

Crosslink authentication (:class:`CrosslinkSecurity`, the swarm key every module holds):
each heartbeat carries a crosslink sequence number ``XL_SEQ`` (the sender's boot epoch,
persisted and incremented at every boot, in the high 32 bits; a per-boot counter in the
low 32) and ``XL_TAG``, HMAC-SHA256 under the swarm key over the sender's module id, the
sequence number and the heartbeat's content, truncated to 16 bytes. A heartbeat without a
valid tag (an impostor), or with a sequence number not above the highest accepted from
that sender (a replay, across restarts of either end: the per-sender highest is
persisted), is dropped and counted (``XL_REJECTED``, event ``CROSSLINK_REJECTED`` at most
once a second) and changes nothing. Without a swarm key (unit tests, a lone module) the
crosslink is unauthenticated and the boot says so in an event.
"""

from __future__ import annotations

import contextlib
import hashlib
import hmac
import math
from dataclasses import dataclass, field

from fsw.apps.topics import CROSSLINK_TOPIC
from fsw.core.commands import NoArgs, command
from fsw.core.component import Component
from fsw.core.events import EventSpec, Severity
from fsw.core.executive import FlightCore
from fsw.core.modes import SEQUENCE, Mode
from fsw.core.parameters import ParameterSpec
from fsw.core.telemetry import TelemetrySpec, TlmType
from hal.packet_link import CrosslinkMessage, PacketLink, StateStore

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
    #: the map cell it crawls to (None: none) and the cells it has mapped (bit mask)
    claim: int | None = None
    done_mask: int = 0


XL_TAG_LEN = 16


@dataclass
class CrosslinkSecurity:
    """The swarm key (>= 32 bytes) and where the crosslink's sequence state persists
    (``store``: own boot epoch and each sender's highest accepted number; None: memory)."""

    key: bytes
    store: StateStore | None = None
    highest: dict[int, int] = field(default_factory=dict)
    epoch: int = 0

    def __post_init__(self) -> None:
        if len(self.key) < 32 or len(set(self.key)) < 8:
            raise ValueError("swarm key: need >= 32 bytes with >= 8 distinct values")
        data = self.store.load() if self.store is not None else None
        if isinstance(data, dict):
            try:
                self.epoch = int(data.get("epoch", 0)) % 2**32
                self.highest = {int(k): int(v) for k, v in dict(data.get("highest", {})).items()}
            except (TypeError, ValueError):
                self.epoch, self.highest = 0, {}
        self.epoch = (self.epoch + 1) % 2**32
        self._save()

    def _save(self) -> None:
        if self.store is None:
            return
        data = {"epoch": self.epoch, "highest": {str(k): v for k, v in self.highest.items()}}
        with contextlib.suppress(OSError):  # memory still refuses replays; next save retries
            self.store.save(data)

    def tag(self, source: int, seq: int, content: tuple[int, ...]) -> str:
        text = "|".join(["bolas-xl", str(source), str(seq), *map(str, content)]).encode()
        return hmac.new(self.key, text, hashlib.sha256).digest()[:XL_TAG_LEN].hex()

    def check(self, source: int, seq: int, tag: str, content: tuple[int, ...]) -> str | None:
        """None if authentic and fresh (and then recorded), else why not."""
        if not hmac.compare_digest(self.tag(source, seq, content), str(tag)):
            return "tag does not verify"
        if seq <= self.highest.get(source, -1):
            return f"sequence {seq} not above {self.highest.get(source)}: replay"
        self.highest[source] = seq
        self._save()
        return None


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
    XL_SEQ = TelemetrySpec(7, TlmType.U64, "", "heartbeat: crosslink sequence (epoch<<32|n)")
    XL_TAG = TelemetrySpec(8, TlmType.STR, "", "heartbeat: HMAC tag under the swarm key")
    XL_REJECTED = TelemetrySpec(9, TlmType.U64, "", "crosslink messages rejected")
    MAP_CLAIM = TelemetrySpec(10, TlmType.U64, "", "heartbeat: map cell crawled to (255 none)")
    MAP_DONE = TelemetrySpec(11, TlmType.U64, "", "heartbeat: map cells mapped (bit mask)")

    PEER_LOST = EventSpec(1, Severity.WARNING, "module {module} silent for {age:.1f} s: dropped")
    PEER_BACK = EventSpec(2, Severity.INFO, "module {module} heard again")
    AGREEMENT = EventSpec(3, Severity.INFO, "swarm agrees on {phase} (peers {peers})")
    BAD_HEARTBEAT = EventSpec(4, Severity.WARNING, "bad heartbeat from module {module}: {why}")
    CROSSLINK_REJECTED = EventSpec(
        5, Severity.WARNING, "crosslink from module {module} rejected ({count} so far): {why}"
    )
    CROSSLINK_UNAUTHENTICATED = EventSpec(
        6, Severity.WARNING, "no swarm key: crosslink heartbeats are not authenticated"
    )

    def __init__(
        self, core: FlightCore, link: PacketLink | None, security: CrosslinkSecurity | None = None
    ) -> None:
        super().__init__(core.services)
        self.core = core
        self.link = link
        self.security = security
        self.xl_rejected = 0
        self._last_reject_event = -math.inf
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
        self._ids = (g(self.PHASE), g(self.READY_FOR), g(self.HB_SEQ), g(self.MAP_CLAIM),
                     g(self.MAP_DONE))  # fmt: skip
        self.map_claim: int | None = None
        self.map_done = 0
        self._xl_ids = (g(self.XL_SEQ), g(self.XL_TAG))

    # ---------------------------------------------------------------- API for the sequencer
    def propose(self, target: Mode | None) -> None:
        """This module is ready to enter ``target`` (None: no proposal)."""
        if target is not self.proposal:
            self.proposal = target
            self._send_now = True

    def set_map_claim(self, cell: int | None, done_mask: int) -> None:
        """Announce the map cell this module crawls to and the cells it has mapped
        (``fsw.apps.crawl_planner``); sent with the next heartbeat."""
        if not (cell is None or 0 <= cell < NO_PROPOSAL) or not 0 <= done_mask < 2**64:
            raise ValueError(f"map claim {cell!r} / done mask {done_mask!r} out of range")
        self.map_claim, self.map_done = cell, int(done_mask)

    def peer_map_claims(self) -> dict[int, int]:
        """{module: claimed cell} of the live peers that claim one."""
        return {p.module: p.claim for p in self.alive_peers() if p.claim is not None}

    def peer_map_done(self) -> int:
        """The cells the live peers have mapped (OR of their masks)."""
        out = 0
        for p in self.alive_peers():
            out |= p.done_mask
        return out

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
        if self.security is not None and not self._authentic(msg.source, values):
            return
        try:
            code, ready, seq, claim, done = (int(values[i]) for i in self._ids)
            if not 0 <= claim <= NO_PROPOSAL or not 0 <= done < 2**64:
                raise ValueError(f"map claim {claim} / done mask {done} out of range")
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
        claimed = None if claim == NO_PROPOSAL else claim
        if peer is None:
            self.peers[msg.source] = Peer(msg.source, phase, ready_for, msg.t_s, seq,
                                          claim=claimed, done_mask=done)  # fmt: skip
            return
        if not peer.alive:
            self.emit(self.PEER_BACK, module=msg.source)
        peer.phase, peer.ready_for, peer.heard_t_s, peer.seq = phase, ready_for, msg.t_s, seq
        peer.claim, peer.done_mask = claimed, done
        peer.alive = True

    def _authentic(self, source: int, values: dict[int, object]) -> bool:
        """Tag and freshness of a heartbeat; a failure is counted and reported."""
        assert self.security is not None
        try:
            content = tuple(int(values[i]) for i in self._ids)  # type: ignore[call-overload]
            xl_seq = int(values[self._xl_ids[0]])  # type: ignore[call-overload]
            why = self.security.check(source, xl_seq, str(values[self._xl_ids[1]]), content)
        except (KeyError, TypeError, ValueError, OverflowError):
            why = "no crosslink sequence or tag"
        if why is None:
            return True
        self.xl_rejected += 1
        self.set_tlm(self.XL_REJECTED, self.xl_rejected)
        now = self.clock.now_ns() * 1e-9
        if now - self._last_reject_event >= 1.0:
            self._last_reject_event = now
            self.emit(self.CROSSLINK_REJECTED, module=source, count=self.xl_rejected, why=why)
        return False

    def heartbeat_samples(self) -> list[tuple[int, str, int | str]]:
        """The heartbeat's content (with sequence and tag when there is a swarm key)."""
        mode = self.core.modes.mode
        ready = NO_PROPOSAL if self.proposal is None else MODE_CODES.index(self.proposal)
        claim = NO_PROPOSAL if self.map_claim is None else self.map_claim
        content = (MODE_CODES.index(mode), ready, self.seq, claim, self.map_done)
        out: list[tuple[int, str, int | str]] = [
            (self._ids[0], "u8", content[0]),
            (self._ids[1], "u8", content[1]),
            (self._ids[2], "u32", content[2]),
            (self._ids[3], "u8", content[3]),
            (self._ids[4], "u64", content[4]),
        ]
        if self.security is not None:
            xl_seq = (self.security.epoch << 32) | self.seq
            tag = self.security.tag(self.module, xl_seq, content)
            out += [(self._xl_ids[0], "u64", xl_seq), (self._xl_ids[1], "str", tag)]
        return out

    # ---------------------------------------------------------------- the task
    def step(self) -> None:
        """Take heartbeats, age peers, send ours when due."""
        now = self.clock.now_ns() * 1e-9
        if self._boot_s is None:
            self._boot_s = now
            if self.security is None:
                self.emit(self.CROSSLINK_UNAUTHENTICATED)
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
