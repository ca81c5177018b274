"""The telecommand acceptor and the crosslink receive path, each fuzzed with >= 100,000
inputs of their own kind, plus a hypothesis property for each.

Inputs: random bytes, bit flips of valid signed packets (with the packet CRC left broken
or recomputed, so the flip reaches the tag check), truncations and extensions (raw, or
with the length field and CRC made consistent), field alterations re-encoded as valid
packets (sequence number, destination, content), concatenations, and replays of packets
already accepted.

What must hold, counted over every input:

* **0 crashes**: ``TelecommandAcceptor.accept`` returns ``Accepted`` or ``Rejected`` and
  never raises; the link's poll and the swarm's ``receive`` never raise;
* **0 wrong accepts**: only a genuine packet, the first time it arrives, is accepted —
  a mutated, forged, unsigned or replayed one never (for the crosslink: the heartbeat the
  swarm takes — sender, crosslink sequence, phase, proposal, counter — is one the genuine
  sender signed, taken once; the TM envelope around it, time stamp and packet counters,
  is not used by the swarm and not what is authenticated);
* **state unchanged by rejections**: a rejected input leaves the acceptor's anti-replay
  window, arm, key, epoch and accepted count as they were and writes nothing to its
  store; a rejected heartbeat leaves the per-sender window and the peer table as they
  were. Each genuine packet sent after its own mutations is still accepted (forgeries do
  not use up sequence numbers).
"""

from __future__ import annotations

import random
import struct
from dataclasses import dataclass, field
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.ccsds import pus
from drivers.ccsds.auth import Accepted, Rejected, TelecommandAcceptor
from drivers.ccsds.link_state import LinkState
from drivers.ccsds.packets import PACKET_CRC16, build_tc
from drivers.ccsds.source import TelemetrySource
from drivers.packet_link import CROSSLINK_SID, RadioPacketLink
from fsw.apps.swarm import CrosslinkSecurity, Swarm
from fsw.core.executive import FlightCore
from fsw.core.modes import Mode
from tests.drivers.test_packet_link_peek import ListRadio

N_INPUTS = 100_000
KEY = bytes(range(7, 39))
OTHER_KEY = bytes(range(100, 132))
SWARM_KEY = bytes(range(50, 82))
CRITICAL = 0x2602  # an opcode the acceptor treats as critical (arm first)
PLAIN_OPCODES = (0x0201, 0x0101, 0x2301)


# ----------------------------------------------------------------------- mutations
def _fix(raw: bytearray) -> bytes:
    """Length field and packet CRC made consistent with the bytes (a structurally valid
    packet, so only the authentication can refuse it)."""
    if len(raw) < 8:
        return bytes(raw)
    raw[4:6] = struct.pack("!H", (len(raw) - 7) & 0xFFFF)
    raw[-2:] = struct.pack("!H", PACKET_CRC16(bytes(raw[:-2])))
    return bytes(raw)


def mutate(rng: random.Random, good: bytes, others: list[bytes]) -> bytes:
    """One input of the fuzz's kinds (module docstring) derived from ``good``, never
    ``good`` itself (flips that cancel, or a flipped CRC recomputed, are drawn again)."""
    while True:
        out = _mutate_once(rng, good, others)
        if out != good or (others and good in others):
            return out


def _mutate_once(rng: random.Random, good: bytes, others: list[bytes]) -> bytes:
    kind = rng.randrange(8 if others else 7)
    b = bytearray(good)
    if kind == 0:  # random bytes, sometimes behind a plausible header
        b = bytearray(rng.randbytes(rng.randint(0, 120)))
        if b and rng.random() < 0.5:
            b[: min(6, len(b))] = good[: min(6, len(b))]
        return bytes(b)
    if kind == 1:  # bit flips, CRC broken or recomputed
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(b))
            b[i] ^= 1 << rng.randrange(8)
        return _fix(b) if rng.random() < 0.5 else bytes(b)
    if kind == 2:  # truncation, raw or made consistent
        del b[rng.randrange(0, len(b)) :]
        return _fix(b) if rng.random() < 0.5 else bytes(b)
    if kind == 3:  # extension, raw or made consistent
        b[-2:-2] = rng.randbytes(rng.randint(1, 8))
        return _fix(b) if rng.random() < 0.5 else bytes(b) + rng.randbytes(rng.randint(0, 4))
    if kind == 4:  # concatenation with another packet (or with itself)
        other = rng.choice([good, *others])
        return good + other if rng.random() < 0.5 else other + good
    if kind == 5:  # one byte of the header region changed, re-encoded as valid
        i = rng.randrange(0, min(len(b) - 2, 21))
        b[i] = (b[i] + rng.randint(1, 255)) & 0xFF
        return _fix(b)
    if kind == 6:  # one byte of the payload/tag region changed, re-encoded as valid
        i = rng.randrange(min(21, len(b) - 3), len(b) - 2)
        b[i] = (b[i] + rng.randint(1, 255)) & 0xFF
        return _fix(b)
    return rng.choice(others)  # a replay of an earlier (or this) packet


# ----------------------------------------------------------------------- acceptor
@dataclass
class MemoryStore:
    """A ``LinkStateStore`` in memory that counts its writes (starts with a valid record)."""

    saves: int = 0
    problems: list[str] = field(default_factory=list)

    def load(self) -> LinkState:
        return LinkState(0, -1)

    def save(self, state: LinkState) -> None:
        self.saves += 1


def _acceptor_state(acc: TelecommandAcceptor) -> tuple[Any, ...]:
    armed = acc._armed
    arm = None if armed is None else (armed.opcode, armed.digest, armed.t_s)
    window = acc._replay
    return (window.highest, window._seen, arm, acc.accepted, acc.key, acc.key_epoch,
            acc.locked)  # fmt: skip


def _tc(rng: random.Random, seq: int, key: bytes = KEY) -> tuple[bytes, bool]:
    """A genuine signed TC for module 1 (function call, ping, arm or schedule) and whether
    it is an arm of :data:`CRITICAL`."""
    kind = rng.randrange(4)
    if kind == 0:
        args = [("f64", rng.uniform(-1e3, 1e3)), ("u8", rng.randrange(256))]
        service, subtype = 8, pus.PERFORM_FUNCTION
        payload = pus.encode_function(rng.choice(PLAIN_OPCODES), args[: rng.randint(0, 2)])
    elif kind == 1:
        service, subtype, payload = 17, pus.PING, b""
    elif kind == 2:
        service, subtype, payload = 8, pus.ARM_FUNCTION, pus.encode_arm(CRITICAL, [])
    else:
        service, subtype = 11, pus.SCHEDULE_INSERT
        payload = pus.encode_schedule_insert([])
    raw = build_tc(1, seq % 16384, service, subtype, payload, key=key, spi=1, sequence_number=seq)
    return raw, kind == 2


class AcceptorFuzz:
    """The acceptor under fuzz and the tallies of the module docstring."""

    def __init__(self) -> None:
        self.store = MemoryStore()
        self.acc = TelecommandAcceptor(1, KEY, frozenset({CRITICAL}), store=self.store)  # type: ignore[arg-type]
        self.acc.notices.clear()
        self.inputs = self.wrong = self.changed = self.lost = 0
        self.accepted_once: set[bytes] = set()
        self.seq = 0
        self.now = 0.0

    def feed(self, raw: bytes, genuine_fresh: bool) -> bool:
        """One input; True if accepted. Tallies wrong accepts and state changes."""
        before, saves = _acceptor_state(self.acc), self.store.saves
        result = self.acc.accept(raw, self.now)
        self.inputs += 1
        assert isinstance(result, Accepted | Rejected)
        if isinstance(result, Accepted):
            self.wrong += not genuine_fresh or raw in self.accepted_once
            self.accepted_once.add(raw)
            return True
        self.changed += _acceptor_state(self.acc) != before or self.store.saves != saves
        return False

    def round(self, rng: random.Random) -> None:
        """A genuine TC, its mutations (and replays) before and after it."""
        self.seq += rng.randint(1, 3)
        self.now += 0.5
        good, is_arm = _tc(rng, self.seq)
        old = list(self.accepted_once)[-8:] if rng.random() < 0.3 else []
        for _ in range(rng.randint(1, 4)):
            self.feed(mutate(rng, good, old), genuine_fresh=False)
        self.lost += not self.feed(good, genuine_fresh=True)
        for _ in range(rng.randint(0, 2)):
            self.feed(mutate(rng, good, [good, *old]), genuine_fresh=False)
        if is_arm and rng.random() < 0.5:  # the armed critical command itself
            self.seq += 1
            crit = build_tc(1, self.seq % 16384, 8, pus.PERFORM_FUNCTION,
                            pus.encode_function(CRITICAL, []), key=KEY, spi=1,
                            sequence_number=self.seq)  # fmt: skip
            self.lost += not self.feed(crit, genuine_fresh=True)
        if rng.random() < 0.05:  # a forgery under another key, well formed
            forged, _ = _tc(rng, self.seq + 1, OTHER_KEY)
            self.feed(forged, genuine_fresh=False)


@pytest.mark.slow
def test_acceptor_fuzz_100k() -> None:
    fuzz, rng = AcceptorFuzz(), random.Random("acceptor")
    while fuzz.inputs < N_INPUTS:
        fuzz.round(rng)
    assert (fuzz.wrong, fuzz.changed, fuzz.lost) == (0, 0, 0)
    assert fuzz.acc.accepted == len(fuzz.accepted_once) == fuzz.store.saves


@settings(max_examples=300, deadline=None)
@given(
    st.integers(0, 2**32),
    st.lists(
        st.one_of(
            st.binary(max_size=96),
            st.tuples(st.integers(0, 7), st.randoms(use_true_random=False)),
        ),
        max_size=8,
    ),
)
def test_acceptor_property_only_genuine_fresh_tcs_pass(seed: int, items: list[Any]) -> None:
    """Any mix of arbitrary bytes and mutations around one genuine TC: only the genuine TC
    is accepted, once; nothing else changes the acceptor's state."""
    fuzz = AcceptorFuzz()
    good, _ = _tc(random.Random(seed), 5)
    for item in items:
        if isinstance(item, bytes):
            fuzz.feed(item, genuine_fresh=False)
        else:
            fuzz.feed(mutate(item[1], good, []), genuine_fresh=False)
    assert fuzz.feed(good, genuine_fresh=True)
    assert not fuzz.feed(good, genuine_fresh=False)
    assert (fuzz.wrong, fuzz.changed) == (0, 0)


# ----------------------------------------------------------------------- crosslink


class CrosslinkFuzz:
    """Module 1's link and swarm receiving module 2's (genuine) heartbeats and the fuzz."""

    def __init__(self) -> None:
        self.radio = ListRadio()
        self.link = RadioPacketLink(self.radio, 1, KEY)  # type: ignore[arg-type]
        self.rx_core = FlightCore({"module_id": 1})
        self.swarm = Swarm(self.rx_core, None, CrosslinkSecurity(SWARM_KEY))
        tx_core = FlightCore({"module_id": 2})
        self.sender = Swarm(tx_core, None, CrosslinkSecurity(SWARM_KEY))
        self.source = TelemetrySource(2)
        self.inputs = self.wrong = self.changed = self.lost = 0
        self.taken: set[tuple[int, ...]] = set()
        self.signed: set[tuple[int, ...]] = set()
        self.t = 0.0

    def heartbeat(self, rng: random.Random) -> tuple[bytes, list[Any]]:
        """Module 2's next genuine heartbeat packet and its samples."""
        self.sender.seq += 1
        self.sender.proposal = rng.choice([None, *list(Mode)])
        samples = self.sender.heartbeat_samples()
        self.signed.add(self._key(samples))
        return self.source.housekeeping(self.t, samples, CROSSLINK_SID), samples

    @staticmethod
    def _key(samples: Any) -> tuple[int, ...]:
        """What the swarm takes from a heartbeat: content and crosslink sequence."""
        values = [s[2] for s in samples]  # content fields, then sequence and tag
        return (*(int(v) for v in values[:-2]), int(values[-2]))

    def _state(self) -> tuple[Any, ...]:
        peers = tuple(sorted((k, p.phase, p.ready_for, p.seq) for k, p in self.swarm.peers.items()))
        return dict(self.swarm.security.highest), self.swarm.rx, peers  # type: ignore[union-attr]

    def feed(self, raw: bytes) -> bool:
        """One received packet through poll and the swarm; True if a heartbeat was taken."""
        before = self._state()
        rx_before = self.swarm.rx
        self.radio.rx.append(raw)
        inbox = self.link.poll(self.t)
        for msg in inbox.crosslink:
            self.swarm.receive(msg)
        self.inputs += 1
        if self.swarm.rx == rx_before:
            self.changed += self._state() != before
            return False
        peer = self.swarm.peers[2]
        xl_seq = self.swarm.security.highest[2]  # type: ignore[union-attr]
        taken = (MODE_INDEX[peer.phase], 255 if peer.ready_for is None
                 else MODE_INDEX[peer.ready_for], peer.seq,
                 255 if peer.claim is None else peer.claim, peer.done_mask, xl_seq)  # fmt: skip
        self.wrong += taken not in self.signed or taken in self.taken
        self.taken.add(taken)
        return True

    def forge(self, rng: random.Random, samples: list[Any]) -> bytes:
        """A well-formed heartbeat with one field changed (tag kept): content, crosslink
        sequence, the tag itself, or the claimed sender."""
        s = [list(x) for x in samples]  # content fields, then sequence and tag
        n_content = len(s) - 2
        field_ = rng.randrange(n_content + 2)
        if field_ < n_content:
            s[field_][2] = (int(s[field_][2]) + rng.randint(1, 5)) % 256
        elif field_ == n_content:
            s[-2][2] = int(s[-2][2]) + rng.randint(1, 2**20)
        else:
            tag = bytearray(bytes.fromhex(str(s[-1][2])))
            tag[rng.randrange(len(tag))] ^= 1 << rng.randrange(8)
            s[-1][2] = tag.hex()
        src = TelemetrySource(3) if rng.random() < 0.2 else self.source
        return src.housekeeping(self.t, [tuple(x) for x in s], CROSSLINK_SID)

    def round(self, rng: random.Random) -> None:
        self.t += 0.25
        good, samples = self.heartbeat(rng)
        old = [good] if rng.random() < 0.5 else []
        for _ in range(rng.randint(1, 3)):
            self.feed(self.forge(rng, samples) if rng.random() < 0.4 else mutate(rng, good, []))
        self.feed(good)
        for _ in range(rng.randint(0, 3)):
            self.feed(mutate(rng, good, old))
        self.lost += self._key(samples) not in self.taken


MODE_INDEX = {m: i for i, m in enumerate(Mode)}


@pytest.mark.slow
def test_crosslink_fuzz_100k() -> None:
    fuzz, rng = CrosslinkFuzz(), random.Random("crosslink")
    while fuzz.inputs < N_INPUTS:
        fuzz.round(rng)
    assert (fuzz.wrong, fuzz.changed, fuzz.lost) == (0, 0, 0)
    assert fuzz.swarm.xl_rejected > N_INPUTS // 4  # the authenticator did the refusing


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.one_of(
            st.binary(max_size=96),
            st.tuples(st.booleans(), st.randoms(use_true_random=False)),
        ),
        max_size=8,
    )
)
def test_crosslink_property_only_signed_fresh_heartbeats_are_taken(items: list[Any]) -> None:
    """Any mix of arbitrary bytes, forgeries and mutations around one genuine heartbeat:
    only the genuine heartbeat is taken, once; nothing else changes the swarm's state."""
    fuzz = CrosslinkFuzz()
    good, samples = fuzz.heartbeat(random.Random(0))
    for item in items:
        if isinstance(item, bytes):
            fuzz.feed(item)
        else:
            fuzz.feed(fuzz.forge(item[1], samples) if item[0] else mutate(item[1], good, []))
    fuzz.feed(good)
    assert not fuzz.feed(good)
    assert fuzz._key(samples) in fuzz.taken  # from it, or from a copy in another envelope
    assert (fuzz.wrong, fuzz.changed) == (0, 0)
