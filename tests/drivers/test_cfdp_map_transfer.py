"""The map file over CFDP class 2 on the emulated 9600 bit/s UHF link (simulated time)."""

from __future__ import annotations

import zlib
from pathlib import Path

import fastcrc
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from spacepackets.cfdp import Direction
from spacepackets.cfdp.pdu import NakPdu

from drivers.cfdp_link import SEGMENT_LEN, PduReader, wrap_pdu
from drivers.cfdp_source import FileSender
from ground.cfdp_receiver import FileReceiver
from ground.link import LinkConfig, RadioLink
from ground.map_transfer import run_transfer
from hal.map_file import MapFile, encode_map_file

DT_S = 0.05


def _map_bytes(n: int = 2000, seed: int = 1) -> bytes:
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(n, 3))
    pts /= np.linalg.norm(pts, axis=1)[:, None]
    bins = rng.random((24, 48)) < 0.7
    return encode_map_file(MapFile(2, 0.02, 123.5, 0.6 * pts, rng.integers(1, 50, n), bins))


def _transfer(tmp: Path, data: bytes, down: LinkConfig, up: LinkConfig, t_end_s: float):
    """Run sender → link → receiver until delivered or ``t_end_s``; returns (t, tx, rx, link)."""
    src = tmp / "board" / "map.bmap"
    src.parent.mkdir(parents=True)
    src.write_bytes(data)
    link = RadioLink.create(2, uplink=up, downlink=down, seed=7)
    tx = FileSender(2, src.parent)
    rx = FileReceiver(2, tmp / "ground")
    tx.put("map.bmap", "map_m2.bmap", 0.0)
    t = run_transfer(tx, rx, link, 0.0, t_end_s, DT_S)
    return t, tx, rx, link


def test_map_file_delivered_over_lossy_9600_link(tmp_path: Path) -> None:
    """5 % frame loss both ways at 9600 bit/s: the ground's bytes equal the board's."""
    data = _map_bytes()
    lossy = LinkConfig(loss_probability=0.05)
    t, tx, rx, link = _transfer(tmp_path, data, lossy, lossy, 600.0)
    assert tx.delivered, (tx.failed, tx.faults.faults, rx.faults.faults)
    assert rx.received == [tmp_path / "ground" / "map_m2.bmap"]
    got = rx.received[0].read_bytes()
    assert got == data and zlib.crc32(got) == zlib.crc32(data)
    assert link.downlink.stats.lost_random > 0 and tx.stats.resent_bytes > 0
    # airtime bound: the file at 9600 bit/s plus the resent share and PDU overhead
    assert t < 2.0 * len(data) * 8 / 9600 + 30.0


def test_transfer_resumes_after_outage(tmp_path: Path) -> None:
    """Link down from 5 s to 20 s mid-transfer: completes, resending only what was lost."""
    data = _map_bytes()
    airtime_s = len(data) * 8 / 9600
    assert airtime_s > 25.0  # the outage falls inside the first pass
    out = LinkConfig(outages=[(5.0, 20.0)])
    _, tx, rx, link = _transfer(tmp_path, data, out, LinkConfig(outages=[(5.0, 20.0)]), 600.0)
    assert tx.delivered and rx.received[0].read_bytes() == data
    lost = link.downlink.stats.lost_outage
    assert lost > 0
    # not restarted from zero: resent bytes are about the outage's share, far below the file
    assert 0 < tx.stats.resent_bytes <= lost * SEGMENT_LEN < 0.6 * len(data)
    assert tx.stats.file_data_bytes < 1.8 * len(data)


def test_corrupt_crc_never_delivered(tmp_path: Path) -> None:
    """The receiver keeps no file whose bytes differ: a PDU-level bit error is caught."""
    data = _map_bytes(300)
    noisy = LinkConfig(bit_error_rate=2e-4)
    _, tx, rx, link = _transfer(tmp_path, data, noisy, LinkConfig(), 600.0)
    assert link.downlink.stats.corrupted > 0
    assert tx.delivered and rx.received[0].read_bytes() == data


@settings(max_examples=300, derandomize=True, deadline=None)
@given(st.lists(st.binary(max_size=300), max_size=8), st.integers(0, 2**32 - 1))
def test_garbage_pdu_stream_rejected(tmp_path_factory, chunks: list[bytes], seed: int) -> None:
    """Garbage bytes, and well-framed CFDP packets with garbage PDUs, never raise."""
    rx = FileReceiver(2, tmp_path_factory.mktemp("g"))
    rng = np.random.default_rng(seed)
    for i, c in enumerate(chunks):
        rx.receive(c, float(i))
        if c:
            framed = wrap_pdu(c, 2, i, downlink=True)
            cut = int(rng.integers(0, len(framed)))
            rx.receive(framed[:cut], float(i))
            rx.receive(framed[cut:], float(i))
        rx.step(float(i))
    assert rx.received == []
    if any(chunks):
        assert sum(rx.rejected.values()) > 0


_RECORDED: list[bytes] = []


def _recorded_pdus(tmp: Path) -> list[bytes]:
    """The downlink PDUs of one clean transfer of a small map (recorded once)."""
    if not _RECORDED:
        data = _map_bytes(150)
        src = tmp / "m.bmap"
        src.write_bytes(data)
        tx, rx = FileSender(2, tmp), FileReceiver(2, tmp / "rec")
        tx.put("m.bmap", "map_m2.bmap", 0.0)
        reader = PduReader(2, downlink=True)
        t = 0.0
        while not tx.delivered and t < 100.0:
            t += 1.0
            for f in tx.step(t):
                _RECORDED.extend(bytes(p.pack()) for p in reader.feed(f))
                for g in rx.receive(f, t):
                    tx.receive(g, t)
        _RECORDED.append(data)
    return _RECORDED


@settings(max_examples=100, derandomize=True, deadline=None)
@given(st.data())
def test_hostile_valid_crc_pdus_never_deliver_wrong_bytes(tmp_path_factory, data) -> None:
    """A replayed, reordered, duplicated stream of real PDUs with one byte changed and the
    PDU CRC recomputed (a forger's stream): the receiver does not raise, and any file it
    keeps is byte-identical to the board's (the EOF's CRC-32 decides)."""
    tmp = tmp_path_factory.mktemp("h")
    *pdus, original = _recorded_pdus(tmp_path_factory.mktemp("r"))
    order = data.draw(st.lists(st.integers(0, len(pdus) - 1), min_size=1, max_size=60))
    victim = data.draw(st.integers(0, len(order) - 1))
    rx = FileReceiver(2, tmp / "g")
    for i, k in enumerate(order):
        pdu = bytearray(pdus[k])
        if i == victim:
            pos = data.draw(st.integers(0, len(pdu) - 3))
            pdu[pos] ^= data.draw(st.integers(1, 255))
            pdu[-2:] = fastcrc.crc16.ibm_3740(bytes(pdu[:-2])).to_bytes(2, "big")
        for f in rx.receive(wrap_pdu(bytes(pdu), 2, i, downlink=True), float(i)):
            assert f
        rx.step(float(i))
    for path in rx.received:
        assert path.read_bytes() == original


@settings(max_examples=100, derandomize=True, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 2**32 - 1), st.integers(0, 2**32 - 1)), max_size=6))
def test_forged_nak_is_bounded(tmp_path_factory, reqs: list[tuple[int, int]]) -> None:
    """A forged NAK (any segment requests) mid-transfer: the sender neither raises nor
    resends more than the file once per request, and the file still arrives intact."""
    tmp = tmp_path_factory.mktemp("n")
    data = _map_bytes(150)
    src = tmp / "m.bmap"
    src.write_bytes(data)
    tx, rx = FileSender(2, tmp), FileReceiver(2, tmp / "g")
    tx.put("m.bmap", "map_m2.bmap", 0.0)
    t = 0.0
    while not tx.delivered and t < 200.0:
        t += 1.0
        if t == 5.0:
            nak = NakPdu(tx.handler.pdu_conf, 0, len(data), reqs)
            nak.pdu_file_directive.pdu_conf.direction = Direction.TOWARDS_SENDER
            tx.receive(wrap_pdu(bytes(nak.pack()), 2, 0, downlink=False), t)
        for f in tx.step(t):
            for g in rx.receive(f, t):
                tx.receive(g, t)
    assert tx.delivered and rx.received[0].read_bytes() == data
    assert tx.stats.file_data_bytes <= len(data) * (2 + len(reqs))


def test_receivers_do_not_share_lost_segments(tmp_path: Path) -> None:
    """A receiver left missing a segment (its sender gone) does not make another receiver's
    clean transfer NAK that segment forever (cfdp-py 0.7.0 shares one tracker: worked
    around in ``ground.cfdp_receiver``)."""
    data = _map_bytes(150)
    (tmp_path / "m.bmap").write_bytes(data)
    tx = FileSender(2, tmp_path)
    stuck = FileReceiver(2, tmp_path / "stuck")
    tx.put("m.bmap", "map_m2.bmap", 0.0)
    for i in range(40):
        for n, f in enumerate(tx.step(float(i))):
            if not (i == 3 and n == 0):  # one File Data PDU lost, then the sender vanishes
                stuck.receive(f, float(i))
    assert not stuck.received
    _, tx2, rx2, _ = _transfer(tmp_path / "b", data, LinkConfig(), LinkConfig(), 200.0)
    assert tx2.delivered and rx2.received[0].read_bytes() == data
    assert tx2.stats.resent_bytes == 0


def _frames_of_transfer(root: Path, data: bytes) -> list[bytes]:
    root.mkdir(parents=True)
    (root / "map.bmap").write_bytes(data)
    tx, rx = FileSender(2, root), FileReceiver(2, root / "ground")
    tx.put("map.bmap", "map_m2.bmap", 0.0)
    sent: list[bytes] = []
    t = 0.0
    while not tx.delivered and t < 100.0:
        t += 1.0
        for f in tx.step(t):
            sent.append(f)
            for g in rx.receive(f, t):
                tx.receive(g, t)
    assert tx.delivered
    return sent


def test_downlink_does_not_depend_on_where_the_store_is(tmp_path: Path) -> None:
    """The Metadata PDU names the file relative to the module's store, so the same file
    sent from two stores gives the same frames, bit for bit (the SITL is a function of
    its configuration and seed), and no host path goes on the air."""
    data = _map_bytes(150)
    a = _frames_of_transfer(tmp_path / "one", data)
    b = _frames_of_transfer(tmp_path / "elsewhere" / "two", data)
    assert a == b
    assert not any(str(tmp_path).encode() in f for f in a)


@pytest.mark.parametrize("name", ["/etc/passwd", "../outside.bmap", ""])
def test_source_name_must_stay_inside_the_store(tmp_path: Path, name: str) -> None:
    with pytest.raises(ValueError, match="inside the store"):
        FileSender(2, tmp_path).put(name, "x.bmap", 0.0)


def test_a_pdu_with_bytes_behind_it_is_refused(tmp_path: Path) -> None:
    """cfdp-py parses a PDU by its own length field and ignores what follows: the reader
    refuses a PDU whose bytes run on (counted as ``pdu:length``)."""
    pdus = _recorded_pdus(tmp_path)[:-1]
    reader = PduReader(2, downlink=True)
    assert all(reader.parse_pdu(p) is not None for p in pdus)
    assert all(reader.parse_pdu(p + b"\x00") is None for p in pdus)
    assert sum(reader.rejected.values()) == len(pdus)
    assert reader.rejected["pdu:length"] >= len(pdus) - 2  # (a few the parser refuses itself)
