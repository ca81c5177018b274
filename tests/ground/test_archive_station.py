"""Ground station + archive: nothing received is lost, and gaps are recorded, not filled.

Facts tested: under a loss-free link every packet sent is archived (count and content);
under a lossy link (random loss, bit errors, an outage) archived packets + recorded gap
counts = packets sent (sequence counts are 14 bit and wrap at 16384, CCSDS 133.0-B-2
§4.1.3.4.2); every received frame is stored raw, good or bad; random bytes never raise.
"""

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.ccsds import pus
from drivers.ccsds.framing import encode_frame
from drivers.ccsds.source import TelemetrySource
from ground.archive import Archive
from ground.link import LinkConfig, RadioLink
from ground.station import GroundStation
from tests.ground.conftest import KEYS, hk


def _hk(src, t_s, i):
    return hk(src, t_s, {769: 7.0 + 0.001 * i, 770: -1.5})


def _run(station, link, src, n, dt_s=0.1, t0=0.0):
    t = t0
    for i in range(n):
        t = t0 + i * dt_s
        link.downlink.send(t, encode_frame(_hk(src, t, i)))
        for d in link.downlink.poll(t):
            station.receive(link.module, d.t_s, d.frame)
    for d in link.downlink.poll(t + 1e6):
        station.receive(link.module, d.t_s, d.frame)


def test_loss_free_link_archives_every_packet(dictionary):
    station = GroundStation(dictionary, KEYS, Archive(first_seq=0))
    src = TelemetrySource(1)
    _run(station, RadioLink.create(1), src, 200)
    a = station.archive
    assert a.count("packets") == 200 and a.count("gaps") == 0
    v = a.samples("power.battery_v", module=1)
    assert len(v) == 200 and v[5]["units"] == "V"
    assert math.isclose(v[5]["value"], 7.005) and math.isclose(v[5]["t_s"], 0.5)
    assert [p["seq_count"] for p in a.packets()] == list(range(200))


def test_lossy_link_archived_plus_gaps_equals_sent(dictionary):
    """Loss 10 %, BER 1e-4, an outage; sequence counts start near the wrap (16300)."""
    cfg = LinkConfig(loss_probability=0.1, bit_error_rate=1e-4, outages=[(20.0, 25.0)])
    link = RadioLink.create(1, downlink=cfg, seed=42)
    station = GroundStation(dictionary, KEYS, Archive(first_seq=16300))
    src = TelemetrySource(1, first_seq=16300)
    n = 600
    _run(station, link, src, n)
    # the final packet goes over a clean link: losses after the last arrival are not
    # observable by any receiver until something arrives
    clean = RadioLink.create(1)
    clean.downlink.send(1e5, encode_frame(_hk(src, 1e5, n)))
    for d in clean.downlink.poll(2e5):
        station.receive(1, d.t_s, d.frame)
    a = station.archive
    sent = n + 1
    assert link.downlink.stats.lost_outage > 0 and link.downlink.stats.corrupted > 0
    assert a.count("packets") + a.missing_total() == sent
    assert a.count("packets") < sent
    # every uncorrupted delivery decoded; every corrupted one is kept raw as a bad frame
    # (a flip that makes a FEND splits one delivery into two stored frames)
    stats = link.downlink.stats
    assert a.count("packets") == stats.delivered - stats.corrupted + 1
    corrupt = a.db.execute("SELECT COUNT(*) FROM frames WHERE status != 'ok'").fetchone()[0]
    assert corrupt >= stats.corrupted
    assert a.count("frames") == a.count("packets") + corrupt
    # gaps are never filled: no packet row exists for a missing count
    seqs = {p["seq_count"] for p in a.packets()}
    for g in a.gaps():
        first = g["next_seq"] - g["missing"] if g["after_seq"] is None else g["after_seq"] + 1
        for k in range(g["missing"]):
            assert (first + k) % 16384 not in seqs


def test_events_verifications_and_unknown_channels_are_decoded(dictionary):
    station = GroundStation(dictionary, KEYS)
    src = TelemetrySource(2)
    up = station.command(2, "modes.SET_MODE", ["CAPTURE"])
    from drivers.ccsds.packets import parse_tc

    tc = parse_tc(up.packet)
    frames = [
        src.event(1.0, 3, [("str", "adcs"), ("f64", 0.0125)], pus.Severity.LOW),
        src.verification(1.5, pus.Verification.ACCEPTANCE_SUCCESS, tc),
        hk(src, 2.0, {258: "CAPTURE"}),
        src.ping_reply(2.5),
        src.structure(3.0, 0x99, 1, [("u8", 4)]),  # a structure the dictionary lacks
        src.structure(3.5, 1, 1, [("u8", 4)]),  # SID 1 holds a str: wrong layout
    ]
    results = station.receive(2, 3.0, b"".join(encode_frame(f) for f in frames))
    assert [r.decoded.get("kind") for r in results] == [
        "event",
        "verification",
        "housekeeping",
        "ping_reply",
        None,
        None,
    ]
    assert "structure id 153 is not declared" in results[4].decoded["error"]
    assert "truncated" in results[5].decoded["error"]
    assert station.archive.count("samples") == 1
    (ev,) = station.archive.events(module=2)
    assert ev["text"] == "task adcs overran by 0.013 s" and ev["severity"] == "WARNING"
    assert results[1].decoded["command"] == "modes.SET_MODE"
    assert station.archive.samples("modes.mode")[0]["value"] == "CAPTURE"


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=200))
def test_random_downlink_bytes_never_raise_and_are_kept(data):
    station = GroundStation(Archive_dictionary(), KEYS)
    out = station.receive(1, 0.0, b"\xc0" + data + b"\xc0")
    frames = station.archive.count("frames")
    assert frames == len(out)
    assert station.archive.count("packets") <= frames


def Archive_dictionary():
    from ground.dictionary import Dictionary
    from tests.ground.conftest import DICTIONARY

    return Dictionary.from_data(DICTIONARY)


def test_reopened_archive_goes_on_detecting_gaps(tmp_path, dictionary):
    path = tmp_path / "a.sqlite"
    src = TelemetrySource(1)
    with Archive(path) as a:
        GroundStation(dictionary, KEYS, a).receive(1, 0.0, encode_frame(src.ping_reply(0.0)))
    src.ping_reply(1.0)  # lost
    with Archive(path) as a:
        GroundStation(dictionary, KEYS, a).receive(1, 2.0, encode_frame(src.ping_reply(2.0)))
        assert a.gaps() == [
            {"module": 1, "apid": 1, "after_seq": 0, "next_seq": 2, "missing": 1, "rx_t_s": 2.0}
        ]


def test_csv_export(tmp_path, dictionary):
    station = GroundStation(dictionary, KEYS)
    src = TelemetrySource(1)
    station.receive(1, 0.0, encode_frame(_hk(src, 0.0, 0)))
    n = station.archive.export_csv(tmp_path / "x.csv")
    lines = (tmp_path / "x.csv").read_text().splitlines()
    assert n == 2 and lines[0] == "module,t_s,channel,value,units"
    assert lines[1].startswith("1,0.0,power.battery_v,7.0,V")


class _Tm:
    """The fields of a TM packet ``Archive.record_packet`` reads."""

    apid, seq_count, service, subtype, t_s = 1, 0, 3, 25, 12.5


@settings(max_examples=80, deadline=None)
@given(
    values=st.lists(
        st.one_of(
            st.floats(allow_nan=True, allow_infinity=True), st.integers(-(2**70), 2**70),
            st.booleans(), st.none(), st.text(max_size=5), st.binary(max_size=3),
            st.lists(st.floats(allow_nan=True), max_size=2),
        ),
        max_size=8,
    )
)  # fmt: skip
def test_sample_rows_hold_number_and_json_of_each_value(values):
    """The samples table's ``value`` and ``json`` columns (floats and ints written in
    line). Reference: the archive's ``_number`` and ``_json`` of each value, row by row,
    read back from SQLite (non-finite floats included: JSON strings)."""
    from ground.archive import _json, _number

    archive = Archive()
    samples = [(f"c.{i}", i, v, "u") for i, v in enumerate(values)]
    pid = archive.record_packet(archive.record_frame(12.5, 1, b"x"), 1, _Tm(), 12.6, {}, samples)
    rows = archive.db.execute(
        "SELECT * FROM samples WHERE packet_id = ? ORDER BY rowid", (pid,)
    ).fetchall()
    want = [(pid, 1, f"c.{i}", i, 12.5, _number(v), _json(v), "u") for i, v in enumerate(values)]
    # SQLite stores a NaN REAL as NULL
    want = [(*w[:5], None if isinstance(w[5], float) and math.isnan(w[5]) else w[5], *w[6:])
            for w in want]  # fmt: skip
    assert rows == want
