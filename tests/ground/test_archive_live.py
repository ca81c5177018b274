"""The archive read while it is written: read-only opens never wait for the writer's
lock, ``tlm --follow`` prints samples as they are committed."""

from __future__ import annotations

import json
import os
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from bolas.cli import main
from drivers.ccsds.framing import encode_frame
from drivers.ccsds.source import TelemetrySource
from ground.archive import Archive
from ground.station import GroundStation
from tests.ground.conftest import DICTIONARY, KEYS, hk

pytestmark = pytest.mark.timeout(120)


def _writer(path: Path) -> tuple[GroundStation, TelemetrySource]:
    from ground.dictionary import Dictionary

    archive = Archive(path, commit_every=10_000, commit_interval_s=1e9)
    return GroundStation(Dictionary.from_data(DICTIONARY), KEYS, archive), TelemetrySource(1)


def _send(station: GroundStation, src: TelemetrySource, i: int) -> None:
    station.receive(1, float(i), encode_frame(hk(src, float(i), {769: 7.0 + i})))


def test_read_commands_run_while_the_writer_holds_its_transaction(tmp_path, capsys) -> None:
    """The station has committed 3 samples and holds 2 more uncommitted (its write
    transaction open): `ground tlm` answers at once with the 3 (a reader that wrote a
    PRAGMA would wait for the lock and fail with 'database is locked')."""
    path = tmp_path / "a.sqlite"
    station, src = _writer(path)
    for i in range(3):
        _send(station, src, i)
    station.flush()
    for i in range(3, 5):
        _send(station, src, i)
    assert station.archive.uncommitted_frames == 2
    code = main(["ground", "tlm", "power.battery_v", "--archive", str(path), "--json"])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert [s["value"] for s in json.loads(out.out)["samples"]] == [7.0, 8.0, 9.0]
    station.close()  # the writer was never blocked either
    with Archive(path, read_only=True) as ro:
        assert len(ro.samples("power.battery_v")) == 5
        with pytest.raises(sqlite3.OperationalError, match="readonly"):
            ro.db.execute("DELETE FROM samples")


def test_read_only_open_of_a_missing_or_foreign_file_is_a_clear_error(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="does not exist"):
        Archive(tmp_path / "none.sqlite", read_only=True)
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"not a database at all" * 100)
    with pytest.raises(ValueError, match="not an SQLite archive"):
        Archive(junk, read_only=True)


def test_tlm_follow_prints_samples_as_they_are_committed(tmp_path) -> None:
    """`tlm --follow` started on an archive with 2 samples prints those, then each of 3
    samples the station commits afterwards, in order, and stops after 5."""
    path = tmp_path / "b.sqlite"
    station, src = _writer(path)
    for i in range(2):
        _send(station, src, i)
    station.flush()
    argv = [sys.executable, "-m", "bolas.cli", "ground", "tlm", "power.battery_v"]
    argv += ["--archive", str(path), "--follow", "--max-samples", "5", "--interval", "0.02"]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
    )
    assert proc.stdout is not None
    lines = [proc.stdout.readline() for _ in range(2)]  # waits for the follower's output
    for i in range(2, 5):
        _send(station, src, i)
        station.flush()
        lines.append(proc.stdout.readline())
    proc.wait(timeout=60)
    station.close()
    assert proc.returncode == 0, proc.stderr.read() if proc.stderr else ""
    assert [json.loads(ln)["value"] for ln in lines] == [7.0, 8.0, 9.0, 10.0, 11.0]
