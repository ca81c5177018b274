"""Beacon space packets: built, parsed, independently decoded, never filed as errors."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from spacepackets.ccsds.spacepacket import SpacePacketHeader

from drivers.ccsds.beacon import BEACON_APID_BASE, build_beacon, parse_beacon, peek_beacon
from drivers.ccsds.errors import DecodeError
from drivers.ccsds.framing import encode_frame
from drivers.ccsds.source import TelemetrySource
from drivers.packet_link import RadioPacketLink
from ground.archive import Archive
from ground.dictionary import Dictionary
from ground.station import GroundStation

TEXT = b"BOLAS m2 DISPOSAL inflated=1"


def test_beacon_is_a_space_packet_spacepackets_reads() -> None:
    """spacepackets (independent) unpacks it: TM, no secondary header, APID 0x400 + m,
    the length field covering exactly the u8 length + text."""
    raw = build_beacon(2, TEXT)
    head = SpacePacketHeader.unpack(raw)
    assert head.apid == BEACON_APID_BASE + 2 and not head.sec_header_flag
    assert head.packet_len == len(raw) and raw[6:] == bytes((len(TEXT),)) + TEXT
    assert parse_beacon(raw).text == TEXT.decode() and parse_beacon(raw).module == 2


def test_bad_beacons_are_refused() -> None:
    with pytest.raises(ValueError, match="printable"):
        build_beacon(1, b"bell\x07")
    with pytest.raises(ValueError, match=r"1\.\.255"):
        build_beacon(1, b"")
    raw = bytearray(build_beacon(1, TEXT))
    with pytest.raises(DecodeError):
        parse_beacon(bytes(raw[:-1]))
    raw[6] += 1  # length byte disagrees with the header
    with pytest.raises(DecodeError):
        parse_beacon(bytes(raw))
    assert not peek_beacon(TelemetrySource(1).ping_reply(0.0))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=80))
def test_random_bytes_parse_or_raise_decode_error(data: bytes) -> None:
    try:
        beacon = parse_beacon(data)
    except DecodeError:
        return
    assert build_beacon(beacon.module, beacon.text.encode()) == data


class _Radio:
    def __init__(self) -> None:
        self.beacon: tuple[bool, float, bytes] | None = None

    def set_beacon(self, enabled: bool, period_s: float, payload: bytes):  # type: ignore[no-untyped-def]
        from hal.health import CommandResult

        self.beacon = (enabled, period_s, payload)
        return CommandResult(True, 0.0)


def test_the_link_wraps_the_beacon_and_the_ground_files_it_ok() -> None:
    """What the flight hands the radio is a beacon packet; the ground station, fed the
    radio's repeats between telemetry packets, files them as beacons, no error frame."""
    radio = _Radio()
    link = RadioPacketLink(radio, 3, bytes(range(32)))  # type: ignore[arg-type]
    assert link.set_beacon(True, 10.0, TEXT).ok
    assert radio.beacon is not None
    packet = radio.beacon[2]
    assert parse_beacon(packet).module == 3
    station = GroundStation(Dictionary([], []), {}, Archive())
    src = TelemetrySource(3)
    stream = b"".join(
        encode_frame(p) for p in (src.ping_reply(1.0), packet, packet, src.ping_reply(2.0))
    )
    station.receive(3, 5.0, stream)
    statuses = [r[0] for r in station.archive.db.execute("SELECT status FROM frames")]
    assert statuses == ["ok"] * 4
    kinds = [r[0] for r in station.archive.db.execute("SELECT decoded FROM packets")]
    assert sum('"beacon"' in k for k in kinds) == 2
    assert station.archive.count("gaps") == 0
    assert not link.set_beacon(True, 10.0, b"\x00binary").ok  # refused, nothing sent
