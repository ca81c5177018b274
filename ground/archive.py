"""The telemetry archive: every received frame and packet, raw and decoded, in SQLite.

Schema (version 1; ``PRAGMA user_version``)::

    frames   every frame the ground received, whether or not it decoded
      id INTEGER PRIMARY KEY, rx_t_s REAL (ground receive time, s), module INTEGER
      (the link it came in on; NULL if unknown), raw BLOB (the packet bytes, or the
      undecodable frame), status TEXT ('ok' or a DecodeReason value), detail TEXT
    packets  every telemetry packet that decoded (one row per 'ok' frame)
      id, frame_id → frames.id, module, apid, seq_count (CCSDS, 14 bit), service,
      subtype, t_s REAL (on-board time from the CDS time code), rx_t_s,
      late INTEGER (1: duplicate or behind the highest count seen — kept, not merged),
      decoded TEXT (JSON of the decoded service payload)
    samples  one row per housekeeping sample
      packet_id, module, channel TEXT, channel_id, t_s, value REAL (numbers and bools;
      NULL otherwise), value_json TEXT (the value as JSON, always), units TEXT
    events   one row per event report
      packet_id, module, event_id, name, severity, t_s, text, args_json
    gaps     a jump in a CCSDS sequence count: packets that never arrived
      id, module, apid, after_seq (last count seen), next_seq (the count that arrived),
      missing INTEGER (counts skipped, mod 16384), rx_t_s
    seq_state  module, apid, last_seq: the highest count seen, so a reopened archive
      goes on detecting gaps

Indexes: samples (module, channel, t_s), samples (channel, t_s), events (module, t_s),
packets (module, apid, seq_count), frames (module, rx_t_s).

Nothing received is dropped: an undecodable frame is stored raw with its reason; a
duplicate or late packet is stored with ``late = 1``. Gaps are recorded, never filled:
no row is ever invented for a missing count. A jump forward of ``d`` counts
(``1 <= d < 8192``, mod 16384) records a gap of ``d - 1``; ``d = 0`` or ``d >= 8192`` is
a late/duplicate packet. With ``first_seq`` given (SITL: the flight side starts at 0),
a first packet above it records the gap before it.

Durability: writes are committed in batches, not per packet — after ``commit_every``
frames, or once ``commit_interval_s`` of wall time has passed since the last commit
(checked when a frame is recorded), and always on :meth:`Archive.flush` and
:meth:`Archive.close` (which the SITL and the ``bolas ground`` CLI call). A process crash
can therefore lose at most the uncommitted tail (fewer than ``commit_every`` frames, or the
last ``commit_interval_s``); everything committed survives. A file archive runs in WAL mode
with ``synchronous = NORMAL``: a committed batch survives a crash of the process; only a
power loss can roll back the last committed batches, never corrupt the file.

Reading while it is written: ``Archive(path, read_only=True)`` opens the file read-only
(``mode=ro``, no PRAGMA or schema writes), so the read commands (``bolas ground tlm``,
``events``, ``gaps``, ``plot``, ``export``) run while a SITL or station writes it, and see
every committed batch; ``tlm --follow`` polls :meth:`Archive.samples_after`.
"""

from __future__ import annotations

import csv
import json
import math
import sqlite3
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from drivers.ccsds.packets import SEQ_COUNT_MODULO, TmPacket

SCHEMA_VERSION = 1
HALF = SEQ_COUNT_MODULO // 2

_SCHEMA = """
CREATE TABLE IF NOT EXISTS frames (
    id INTEGER PRIMARY KEY, rx_t_s REAL NOT NULL, module INTEGER, raw BLOB NOT NULL,
    status TEXT NOT NULL, detail TEXT);
CREATE TABLE IF NOT EXISTS packets (
    id INTEGER PRIMARY KEY, frame_id INTEGER NOT NULL REFERENCES frames(id),
    module INTEGER NOT NULL, apid INTEGER NOT NULL, seq_count INTEGER NOT NULL,
    service INTEGER NOT NULL, subtype INTEGER NOT NULL, t_s REAL NOT NULL,
    rx_t_s REAL NOT NULL, late INTEGER NOT NULL DEFAULT 0, decoded TEXT);
CREATE TABLE IF NOT EXISTS samples (
    packet_id INTEGER NOT NULL REFERENCES packets(id), module INTEGER NOT NULL,
    channel TEXT NOT NULL, channel_id INTEGER NOT NULL, t_s REAL NOT NULL, value REAL,
    value_json TEXT NOT NULL, units TEXT);
CREATE TABLE IF NOT EXISTS events (
    packet_id INTEGER NOT NULL REFERENCES packets(id), module INTEGER NOT NULL,
    event_id INTEGER NOT NULL, name TEXT, severity TEXT, t_s REAL NOT NULL, text TEXT,
    args_json TEXT);
CREATE TABLE IF NOT EXISTS gaps (
    id INTEGER PRIMARY KEY, module INTEGER NOT NULL, apid INTEGER NOT NULL,
    after_seq INTEGER, next_seq INTEGER NOT NULL, missing INTEGER NOT NULL,
    rx_t_s REAL NOT NULL);
CREATE TABLE IF NOT EXISTS seq_state (
    module INTEGER NOT NULL, apid INTEGER NOT NULL, last_seq INTEGER NOT NULL,
    PRIMARY KEY (module, apid));
CREATE INDEX IF NOT EXISTS samples_module_channel_t ON samples (module, channel, t_s);
CREATE INDEX IF NOT EXISTS samples_channel_t ON samples (channel, t_s);
CREATE INDEX IF NOT EXISTS events_module_t ON events (module, t_s);
CREATE INDEX IF NOT EXISTS packets_module_apid_seq ON packets (module, apid, seq_count);
CREATE INDEX IF NOT EXISTS frames_module_t ON frames (module, rx_t_s);
"""


def _default(v: Any) -> Any:
    if isinstance(v, bytes | bytearray):
        return v.hex()
    if hasattr(v, "tolist"):
        return v.tolist()
    return str(v)


_dumps = json.JSONEncoder(allow_nan=False, default=_default).encode


def _json(value: Any) -> str:
    """``value`` as JSON: non-finite floats as strings ("nan", "inf"), bytes as hex, numpy
    values as lists/numbers, other non-JSON objects by ``str``.

    Scalars are written directly and containers through one C-encoder call; when that meets
    a non-finite float or a key JSON cannot take, the reference :func:`_json_reference`
    (which walks the value) does it. The text is the reference's for every value with
    ``str``, ``int`` or ``float`` dict keys — all the station produces (channel and field
    names; records come from ``json.loads``). Only ``bool``/``None`` keys differ: JSON's
    ``true``/``null`` here, ``str()``'s ``True``/``None`` in the reference; and keys that
    collide once written (``3`` and ``"3"`` in one dict) appear twice here, once there."""
    t = type(value)
    if t is str:
        return _dumps(value)
    if t is bool:
        return "true" if value else "false"
    if t is int:
        return int.__repr__(value)
    if t is float:
        return float.__repr__(value) if math.isfinite(value) else _dumps(str(value))
    if value is None:
        return "null"
    if t is dict or t is list or t is tuple:
        try:
            return _dumps(value)
        except (ValueError, TypeError):
            pass
    return _json_reference(value)


def _json_reference(value: Any) -> str:
    """The original (slow) encoding that :func:`_json` reproduces."""

    def default(v: Any) -> Any:
        if isinstance(v, bytes | bytearray):
            return v.hex()
        if hasattr(v, "tolist"):
            return v.tolist()
        return str(v)

    def clean(v: Any) -> Any:
        if isinstance(v, float) and not math.isfinite(v):
            return str(v)
        if isinstance(v, dict):
            return {str(k): clean(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [clean(x) for x in v]
        return v

    return json.dumps(clean(value), default=default, allow_nan=False)


_isfinite = math.isfinite


def _number(value: Any) -> float | None:
    if isinstance(value, bool | int | float):
        return float(value)
    return None


class Archive:
    """SQLite archive (``":memory:"`` for tests). Use as a context manager or ``close()``.

    ``commit_every`` (frames, >= 1) and ``commit_interval_s`` (wall seconds, >= 0) set the
    commit batching (module docstring); ``commit_every=1`` commits every frame.
    """

    def __init__(
        self,
        path: str | Path = ":memory:",
        *,
        first_seq: int | None = None,
        commit_every: int = 256,
        commit_interval_s: float = 1.0,
        read_only: bool = False,
    ) -> None:
        self.read_only = read_only
        if read_only:
            self._open_read_only(path)
            return
        if first_seq is not None and not 0 <= first_seq < SEQ_COUNT_MODULO:
            raise ValueError(f"first_seq={first_seq} is not a 14-bit sequence count")
        if isinstance(commit_every, bool) or not isinstance(commit_every, int) or commit_every < 1:
            raise ValueError(f"commit_every={commit_every!r}: expected an integer >= 1 (frames)")
        if not commit_interval_s >= 0:
            raise ValueError(f"commit_interval_s={commit_interval_s!r}: expected >= 0 (s)")
        self.path = str(path)
        self.first_seq = first_seq
        self.commit_every = commit_every
        self.commit_interval_s = float(commit_interval_s)
        self.db = sqlite3.connect(self.path)
        version = self.db.execute("PRAGMA user_version").fetchone()[0]
        if version not in (0, SCHEMA_VERSION):
            self.db.close()
            raise ValueError(f"archive {self.path!r} has schema {version}, expected 1")
        if self.path != ":memory:" and not self.path.startswith("file::memory:"):
            self.db.execute("PRAGMA journal_mode = WAL")
            self.db.execute("PRAGMA synchronous = NORMAL")
        self.db.executescript(_SCHEMA)
        self.db.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
        self.db.commit()
        #: (module, apid) -> highest count seen (mirror of ``seq_state``; this is its writer)
        self._last_seq: dict[tuple[int, int], int] = {
            (m, a): s for m, a, s in self.db.execute("SELECT module, apid, last_seq FROM seq_state")
        }
        self._pending = 0
        self._last_commit = time.monotonic()

    def _open_read_only(self, path: str | Path) -> None:
        """Open an existing file for reading only: no PRAGMA or schema write, so a reader
        never takes the write lock from the station recording into it (WAL readers see
        every committed batch while the writer goes on)."""
        self.path = str(path)
        self.first_seq, self.commit_every, self.commit_interval_s = None, 1, 0.0
        if not Path(self.path).is_file():
            raise FileNotFoundError(f"archive {self.path!r} does not exist")
        uri = f"{Path(self.path).resolve().as_uri()}?mode=ro"
        self.db = sqlite3.connect(uri, uri=True, timeout=10.0)
        try:
            version = self.db.execute("PRAGMA user_version").fetchone()[0]
        except sqlite3.DatabaseError as error:
            self.db.close()
            raise ValueError(f"archive {self.path!r} is not an SQLite archive: {error}") from None
        if version != SCHEMA_VERSION:
            self.db.close()
            raise ValueError(f"archive {self.path!r} has schema {version}, expected 1")
        self._last_seq = {}
        self._pending = 0
        self._last_commit = time.monotonic()

    def __enter__(self) -> Archive:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Commit everything recorded and close the database."""
        if not self.read_only:
            self.flush()
        self.db.close()

    def flush(self) -> None:
        """Commit everything recorded so far (durable from here on)."""
        self.db.commit()
        self._pending = 0
        self._last_commit = time.monotonic()

    commit = flush

    @property
    def uncommitted_frames(self) -> int:
        """Frames recorded since the last commit (what a crash now would lose)."""
        return self._pending

    def maybe_commit(self) -> None:
        """Commit if the batch is full or old enough (called after each packet and by
        ``GroundStation.receive``; never splits a frame from its packet row)."""
        if self._pending and (
            self._pending >= self.commit_every
            or time.monotonic() - self._last_commit >= self.commit_interval_s
        ):
            self.flush()

    # ------------------------------------------------------------ writing
    def record_frame(
        self, rx_t_s: float, module: int | None, raw: bytes, status: str = "ok", detail: str = ""
    ) -> int:
        """Store one received frame (always, before any decoding is trusted)."""
        cur = self.db.execute(
            "INSERT INTO frames (rx_t_s, module, raw, status, detail) VALUES (?, ?, ?, ?, ?)",
            (rx_t_s, module, bytes(raw), status, detail),
        )
        self._pending += 1
        return int(cur.lastrowid)  # type: ignore[arg-type]

    def _sequence(self, module: int, apid: int, seq: int, rx_t_s: float) -> bool:
        """Update the count state; record a gap if counts were skipped. Returns ``late``."""
        last = self._last_seq.get((module, apid))
        if last is None:
            self._last_seq[(module, apid)] = seq
            self.db.execute("INSERT INTO seq_state VALUES (?, ?, ?)", (module, apid, seq))
            if self.first_seq is not None:
                missing = (seq - self.first_seq) % SEQ_COUNT_MODULO
                if 0 < missing < HALF:
                    self.db.execute(
                        "INSERT INTO gaps (module, apid, after_seq, next_seq, missing, rx_t_s) "
                        "VALUES (?, ?, NULL, ?, ?, ?)",
                        (module, apid, seq, missing, rx_t_s),
                    )
            return False
        d = (seq - last) % SEQ_COUNT_MODULO
        if d == 0 or d >= HALF:
            return True
        if d > 1:
            self.db.execute(
                "INSERT INTO gaps (module, apid, after_seq, next_seq, missing, rx_t_s) "
                "VALUES (?, ?, ?, ?, ?, ?)",
                (module, apid, last, seq, d - 1, rx_t_s),
            )
        self._last_seq[(module, apid)] = seq
        self.db.execute(
            "UPDATE seq_state SET last_seq = ? WHERE module = ? AND apid = ?", (seq, module, apid)
        )
        return False

    def record_packet(
        self,
        frame_id: int,
        module: int,
        tm: TmPacket,
        rx_t_s: float,
        decoded: dict[str, Any],
        samples: Iterable[tuple[str, int, Any, str]] = (),
        events: Iterable[tuple[int, str, str, str, list[Any]]] = (),
    ) -> int:
        """Store one decoded TM packet with its samples ``(channel, id, value, units)`` and
        events ``(event_id, name, severity, text, args)``."""
        late = self._sequence(module, tm.apid, tm.seq_count, rx_t_s)
        cur = self.db.execute(
            "INSERT INTO packets (frame_id, module, apid, seq_count, service, subtype, t_s, "
            "rx_t_s, late, decoded) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (
                frame_id,
                module,
                tm.apid,
                tm.seq_count,
                tm.service,
                tm.subtype,
                tm.t_s,
                rx_t_s,
                int(late),
                _json(decoded),
            ),
        )
        packet_id = int(cur.lastrowid)  # type: ignore[arg-type]
        t_s = tm.t_s
        rows = []
        for name, cid, v, units in samples:
            t = type(v)
            if t is float and _isfinite(v):  # ``_number`` and ``_json`` of a finite float
                rows.append((packet_id, module, name, cid, t_s, v, float.__repr__(v), units))
            elif t is int:  # … and of an int
                rows.append((packet_id, module, name, cid, t_s, float(v), int.__repr__(v), units))
            else:
                rows.append((packet_id, module, name, cid, t_s, _number(v), _json(v), units))
        self.db.executemany("INSERT INTO samples VALUES (?, ?, ?, ?, ?, ?, ?, ?)", rows)
        self.db.executemany(
            "INSERT INTO events VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
            [
                (packet_id, module, eid, name, sev, tm.t_s, text, _json(args))
                for eid, name, sev, text, args in events
            ],
        )
        self.maybe_commit()
        return packet_id

    def record_beacon(self, frame_id: int, module: int, apid: int, rx_t_s: float, text: str) -> int:
        """Store one beacon packet (``drivers.ccsds.beacon``) as a packet row: service and
        subtype 0, on-board time = receive time (a beacon carries none), no gap tracking
        (the radio repeats the same packet, count 0)."""
        cur = self.db.execute(
            "INSERT INTO packets (frame_id, module, apid, seq_count, service, subtype, t_s, "
            "rx_t_s, late, decoded) VALUES (?, ?, ?, 0, 0, 0, ?, ?, 0, ?)",
            (frame_id, module, apid, rx_t_s, rx_t_s, _json({"kind": "beacon", "text": text})),
        )
        self.maybe_commit()
        return int(cur.lastrowid)  # type: ignore[arg-type]

    # ------------------------------------------------------------ reading
    def count(self, table: str, module: int | None = None) -> int:
        if table not in ("frames", "packets", "samples", "events", "gaps"):
            raise ValueError(f"table {table!r} is not an archive table")
        sql = f"SELECT COUNT(*) FROM {table}"
        params: tuple[Any, ...] = ()
        if module is not None:
            sql, params = sql + " WHERE module = ?", (module,)
        return int(self.db.execute(sql, params).fetchone()[0])

    def missing_total(self, module: int | None = None) -> int:
        sql = "SELECT COALESCE(SUM(missing), 0) FROM gaps"
        params: tuple[Any, ...] = ()
        if module is not None:
            sql, params = sql + " WHERE module = ?", (module,)
        return int(self.db.execute(sql, params).fetchone()[0])

    def gaps(self, module: int | None = None) -> list[dict[str, Any]]:
        sql = "SELECT module, apid, after_seq, next_seq, missing, rx_t_s FROM gaps"
        params: tuple[Any, ...] = ()
        if module is not None:
            sql, params = sql + " WHERE module = ?", (module,)
        keys = ("module", "apid", "after_seq", "next_seq", "missing", "rx_t_s")
        return [
            dict(zip(keys, r, strict=True)) for r in self.db.execute(sql + " ORDER BY id", params)
        ]

    def samples(
        self,
        channel: str,
        *,
        module: int | None = None,
        since_s: float | None = None,
        until_s: float | None = None,
    ) -> list[dict[str, Any]]:
        """Samples of ``channel`` in on-board time order."""
        sql = "SELECT module, t_s, value_json, units FROM samples WHERE channel = ?"
        params: list[Any] = [channel]
        if module is not None:
            sql += " AND module = ?"
            params.append(module)
        if since_s is not None:
            sql += " AND t_s >= ?"
            params.append(since_s)
        if until_s is not None:
            sql += " AND t_s <= ?"
            params.append(until_s)
        rows = self.db.execute(sql + " ORDER BY t_s, rowid", params)
        return [
            {"module": m, "t_s": t, "channel": channel, "value": json.loads(v), "units": u}
            for m, t, v, u in rows
        ]

    def samples_after(
        self, channel: str, after_rowid: int = 0, *, module: int | None = None
    ) -> tuple[list[dict[str, Any]], int]:
        """Samples of ``channel`` archived after row ``after_rowid``, in arrival order, and
        the last row id (pass it back to get only newer ones: ``tlm --follow``)."""
        sql = "SELECT rowid, module, t_s, value_json, units FROM samples WHERE channel = ?"
        params: list[Any] = [channel]
        if module is not None:
            sql += " AND module = ?"
            params.append(module)
        rows = list(self.db.execute(sql + " AND rowid > ? ORDER BY rowid", [*params, after_rowid]))
        out = [
            {"module": m, "t_s": t, "channel": channel, "value": json.loads(v), "units": u}
            for _, m, t, v, u in rows
        ]
        return out, (rows[-1][0] if rows else after_rowid)

    def latest(
        self, channel: str, *, module: int | None = None, received_by_s: float | None = None
    ) -> tuple[float, Any] | None:
        """(on-board t_s, value) of the newest sample of ``channel`` received by then."""
        sql = (
            "SELECT s.t_s, s.value_json FROM samples s JOIN packets p ON p.id = s.packet_id "
            "WHERE s.channel = ?"
        )
        params: list[Any] = [channel]
        if module is not None:
            sql += " AND s.module = ?"
            params.append(module)
        if received_by_s is not None:
            sql += " AND p.rx_t_s <= ?"
            params.append(received_by_s)
        row = self.db.execute(sql + " ORDER BY s.t_s DESC, s.rowid DESC LIMIT 1", params).fetchone()
        return None if row is None else (float(row[0]), json.loads(row[1]))

    def channels(self) -> list[str]:
        return [r[0] for r in self.db.execute("SELECT DISTINCT channel FROM samples ORDER BY 1")]

    def events(
        self, *, module: int | None = None, since_s: float | None = None
    ) -> list[dict[str, Any]]:
        sql = "SELECT module, t_s, event_id, name, severity, text FROM events WHERE 1 = 1"
        params: list[Any] = []
        if module is not None:
            sql += " AND module = ?"
            params.append(module)
        if since_s is not None:
            sql += " AND t_s >= ?"
            params.append(since_s)
        keys = ("module", "t_s", "event_id", "name", "severity", "text")
        rows = self.db.execute(sql + " ORDER BY t_s, rowid", params)
        return [dict(zip(keys, r, strict=True)) for r in rows]

    def last_event(self, name: str, module: int) -> dict[str, Any] | None:
        """The event ``name`` (``component.NAME``) from ``module`` archived last (arrival
        order, not on-board time: a rebooted module's clock starts again), or None."""
        row = self.db.execute(
            "SELECT module, t_s, event_id, name, severity, text FROM events "
            "WHERE module = ? AND name = ? ORDER BY rowid DESC LIMIT 1",
            (module, name),
        ).fetchone()
        keys = ("module", "t_s", "event_id", "name", "severity", "text")
        return None if row is None else dict(zip(keys, row, strict=True))

    def packets(self, module: int | None = None) -> list[dict[str, Any]]:
        sql = "SELECT module, apid, seq_count, service, subtype, t_s, rx_t_s, late FROM packets"
        params: tuple[Any, ...] = ()
        if module is not None:
            sql, params = sql + " WHERE module = ?", (module,)
        keys = ("module", "apid", "seq_count", "service", "subtype", "t_s", "rx_t_s", "late")
        return [
            dict(zip(keys, r, strict=True)) for r in self.db.execute(sql + " ORDER BY id", params)
        ]

    def export_csv(self, path: str | Path, channels: Iterable[str] | None = None) -> int:
        """Samples as CSV (module, t_s, channel, value, units); returns the row count."""
        wanted = list(channels) if channels else None
        sql = "SELECT module, t_s, channel, value_json, units FROM samples"
        params: list[Any] = []
        if wanted:
            sql += f" WHERE channel IN ({', '.join('?' * len(wanted))})"
            params = wanted
        n = 0
        with open(path, "w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(["module", "t_s", "channel", "value", "units"])
            for m, t, ch, v, u in self.db.execute(sql + " ORDER BY t_s, rowid", params):
                value = json.loads(v)
                writer.writerow(
                    [
                        m,
                        repr(t),
                        ch,
                        value if not isinstance(value, list | dict) else json.dumps(value),
                        u,
                    ]
                )
                n += 1
        return n
