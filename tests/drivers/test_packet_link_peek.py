"""The flight link drops peers' non-crosslink telemetry on its header bytes alone, and
keeps exactly what a full parse of every packet keeps.

References: the full-parse receive path (``_full_parse_telemetry`` below, the link's code
before the header peek) run on the same packets; :func:`drivers.ccsds.packets.parse_tm`
(spacepackets) for the header fields :func:`~drivers.ccsds.packets.peek_tm` reads.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.ccsds import pus
from drivers.ccsds.errors import DecodeError
from drivers.ccsds.packets import MAX_APID, parse_tm, peek_tm
from drivers.ccsds.source import TelemetrySource
from drivers.packet_link import CROSSLINK_SID, RadioPacketLink
from hal.devices.radio import RadioPacket
from hal.health import CommandResult
from hal.packet_link import CrosslinkMessage, LinkInbox

KEY = bytes(range(32))


@dataclass
class ListRadio:
    rx: list[bytes] = field(default_factory=list)

    def receive_packets(self) -> list[RadioPacket]:
        out, self.rx = [RadioPacket(d, 0.0) for d in self.rx], []
        return out

    def send_packet(self, data: bytes) -> CommandResult:
        return CommandResult(True, 0.0)

    def set_beacon(self, enabled: bool, period_s: float, payload: bytes) -> CommandResult:
        return CommandResult(True, 0.0)


class FullParseLink(RadioPacketLink):
    """The receive path without the header peek: every packet fully parsed."""

    def _telemetry(self, data: bytes, now_s: float, inbox: LinkInbox) -> None:
        try:
            tm = parse_tm(data)
        except DecodeError:
            return
        if tm.apid == self._apid or tm.apid > MAX_APID:
            return
        source = self._source_module(tm.apid)
        if source is None or (tm.service, tm.subtype) != (3, pus.HK_REPORT):
            return
        try:
            report = pus.decode_tm_payload(tm)
        except DecodeError:
            return
        if not isinstance(report, pus.HousekeepingReport) or report.structure_id != CROSSLINK_SID:
            return
        inbox.crosslink.append(CrosslinkMessage(source, tm.t_s, now_s, tuple(report.samples)))


def _packet(kind: int, module: int, t_s: float, value: int) -> bytes:
    src = TelemetrySource(module)
    if kind == 0:
        return src.housekeeping(t_s, [(1, "u8", value % 256), (2, "f64", 0.5)], CROSSLINK_SID)
    if kind == 1:
        return src.structure(t_s, 3, 1, [("u16", value % 65536)])
    return src.event(t_s, 7, [("u8", value % 256)])


_packets = st.lists(
    st.tuples(
        st.integers(0, 2),  # crosslink / plain HK / event
        st.integers(1, 4),  # source module (1 is ours; 4 is not a peer)
        st.floats(0, 1e4),
        st.integers(0, 2**16),
        st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 7)), max_size=2),
        st.integers(0, 40),  # > 30: truncate by (cut - 30) bytes
    ),
    max_size=8,
)


@settings(max_examples=300, deadline=None)
@given(_packets, st.lists(st.binary(max_size=60), max_size=3))
def test_peeked_link_keeps_what_a_full_parse_keeps(specs, garbage) -> None:
    """Real, bit-flipped and truncated packets plus random bytes: same crosslink inbox."""
    raws = []
    for kind, module, t_s, value, flips, cut in specs:
        raw = bytearray(_packet(kind, module, t_s, value))
        for pos, bit in flips:
            raw[pos % len(raw)] ^= 1 << bit
        raws.append(bytes(raw[: len(raw) - (cut - 30)] if cut > 30 else raw))
    raws += garbage
    fast = RadioPacketLink(ListRadio(list(raws)), 1, KEY, peers=(1, 2, 3))  # type: ignore[arg-type]
    ref = FullParseLink(ListRadio(list(raws)), 1, KEY, peers=(1, 2, 3))  # type: ignore[arg-type]
    got, want = fast.poll(5.0), ref.poll(5.0)
    assert got.crosslink == want.crosslink
    assert got.commands == want.commands == []
    assert fast.counters().get("rx_packets", 0) == len(raws)


def test_peers_crosslink_is_kept_and_the_rest_dropped() -> None:
    """Module 1 hears: 2's crosslink (kept), 2's HK and event, its own echo, 4 (no peer)."""
    raws = [_packet(0, 2, 1.0, 5), _packet(1, 2, 1.0, 5), _packet(2, 3, 1.0, 5),
            _packet(0, 1, 1.0, 5), _packet(0, 4, 1.0, 5)]  # fmt: skip
    link = RadioPacketLink(ListRadio(raws), 1, KEY, peers=(1, 2, 3))  # type: ignore[arg-type]
    inbox = link.poll(2.0)
    assert [(m.source, m.samples[0][2]) for m in inbox.crosslink] == [(2, 5)]
    c = link.counters()
    assert (c["crosslink_rx"], c["rx_own_or_idle"], c["rx_other_telemetry"]) == (1, 1, 3)


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2), st.integers(1, MAX_APID), st.floats(0, 1e6), st.integers(0, 2**16))
def test_peek_reads_the_fields_parse_tm_reads(kind, module, t_s, value) -> None:
    raw = _packet(kind, module, t_s, value)
    tm = parse_tm(raw)
    assert peek_tm(raw) == (tm.apid, tm.service, tm.subtype)


@given(st.binary(max_size=40))
def test_peek_never_raises(raw: bytes) -> None:
    head = peek_tm(raw)
    assert head is None or (0 <= head[0] <= 2047 and 0 <= head[1] < 256 and 0 <= head[2] < 256)
