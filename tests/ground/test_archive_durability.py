"""Archive commit batching: nothing received is lost on close; a crash loses at most the
uncommitted tail; the fast JSON encoder writes exactly the reference text.

References: SQLite's transaction semantics (a second connection sees only committed rows;
a process that dies without committing leaves the committed rows intact, WAL mode,
https://sqlite.org/wal.html); :func:`ground.archive._json_reference` (the original
encoder) for the JSON text.
"""

import json
import math
import sqlite3
import subprocess
import sys
import textwrap

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.ccsds.framing import encode_frame
from drivers.ccsds.source import TelemetrySource
from ground.archive import Archive, _json, _json_reference
from ground.station import GroundStation
from tests.ground.conftest import KEYS, hk


def _feed(station, n, t0=0.0):
    src = TelemetrySource(1)
    for i in range(n):
        pkt = hk(src, t0 + 0.1 * i, {769: 7.0 + 0.001 * i, 770: -1.5})
        station.receive(1, t0 + 0.1 * i, encode_frame(pkt))


def _count(path, table="packets"):
    with sqlite3.connect(path) as db:
        return db.execute(f"SELECT COUNT(*) FROM {table}").fetchone()[0]


def test_every_packet_is_in_the_file_after_close(tmp_path, dictionary):
    """Batch far larger than the run, no time trigger: close() alone makes all 300 durable."""
    path = tmp_path / "a.sqlite"
    station = GroundStation(
        dictionary, KEYS, Archive(path, first_seq=0, commit_every=10_000, commit_interval_s=1e9)
    )
    _feed(station, 300)
    assert station.archive.uncommitted_frames == 300
    assert _count(path) == 0  # another reader sees nothing uncommitted
    station.close()
    assert _count(path) == 300 and _count(path, "frames") == 300
    assert _count(path, "samples") == 600
    with Archive(path) as again:
        assert [p["seq_count"] for p in again.packets()] == list(range(300))
        assert again.count("gaps") == 0


def test_reader_sees_every_full_batch_and_flush_commits_the_tail(tmp_path, dictionary):
    """commit_every=32: after 100 packets a second connection sees 96; flush() gives 100."""
    path = tmp_path / "b.sqlite"
    station = GroundStation(dictionary, KEYS, Archive(path, commit_every=32, commit_interval_s=1e9))
    _feed(station, 100)
    assert _count(path) == 96 and station.archive.uncommitted_frames == 4
    station.flush()
    assert _count(path) == 100 and station.archive.uncommitted_frames == 0
    station.close()


def test_crash_loses_only_the_uncommitted_tail(tmp_path):
    """A process killed (os._exit) after 100 packets with commit_every=32 leaves 96."""
    path = tmp_path / "c.sqlite"
    script = textwrap.dedent(
        f"""
        import os
        from drivers.ccsds.framing import encode_frame
        from drivers.ccsds.source import TelemetrySource
        from ground.archive import Archive
        from ground.dictionary import Dictionary
        from ground.station import GroundStation
        st = GroundStation(Dictionary([], []), {{}},
                           Archive({str(path)!r}, commit_every=32, commit_interval_s=1e9))
        src = TelemetrySource(1)
        for i in range(100):
            st.receive(1, 0.1 * i, encode_frame(src.structure(0.1 * i, 1, 1, [("u8", 1)])))
        os._exit(3)
        """
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=60)
    assert proc.returncode == 3, proc.stderr.decode()
    assert _count(path) == 96 and _count(path, "frames") == 96


def test_time_trigger_commits_a_slow_trickle(tmp_path, dictionary):
    """commit_interval_s=0: every packet is committed at once, however small the batch."""
    path = tmp_path / "d.sqlite"
    station = GroundStation(dictionary, KEYS, Archive(path, commit_every=10_000,
                                                      commit_interval_s=0.0))  # fmt: skip
    _feed(station, 5)
    assert _count(path) == 5
    station.close()


def test_file_archive_uses_wal(tmp_path):
    path = tmp_path / "e.sqlite"
    with Archive(path) as a:
        assert a.db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        assert a.db.execute("PRAGMA synchronous").fetchone()[0] == 1  # NORMAL


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"commit_every": 0}, "commit_every"),
        ({"commit_every": 2.5}, "commit_every"),
        ({"commit_every": True}, "commit_every"),
        ({"commit_interval_s": -1.0}, "commit_interval_s"),
        ({"commit_interval_s": math.nan}, "commit_interval_s"),
    ],
)
def test_bad_batching_is_refused_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        Archive(**kwargs)


_scalar = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**70), max_value=2**70)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8)
    | st.binary(max_size=8)
)
_value = st.recursive(
    _scalar,
    lambda inner: (
        st.lists(inner, max_size=4)
        | st.tuples(inner, inner)
        | st.dictionaries(st.text(max_size=6), inner, max_size=4)
        | st.dictionaries(st.integers(-5, 5), inner, max_size=4)
    ),
    max_leaves=20,
)


@settings(max_examples=400, deadline=None)
@given(_value)
def test_fast_json_is_the_reference_text(value):
    """For str or int keys (all the station produces: names; never 3 and "3" in one dict,
    which JSON would write twice and the reference merges) the text is byte-for-byte the
    original encoder's, and it parses as strict JSON (no NaN literals)."""
    text = _json(value)
    assert text == _json_reference(value)
    json.loads(text, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))


def test_fast_json_numpy_and_objects_match_the_reference():
    import numpy as np

    for v in (np.float64(1.5), np.float64("nan"), np.arange(3), {"a": np.int64(4)}, object):
        assert _json(v) == _json_reference(v)
