"""A campaign folder on disk: the spec and one JSON line per finished case.

Layout of ``DIR``:

* ``campaign.json`` — the ``CampaignSpec`` (written once, atomically: temporary file,
  fsync, ``os.replace``);
* ``cases.jsonl`` — one record per finished case, appended by the one coordinating
  process and fsync'ed before the next case counts as done. A line cut short by a crash
  (no trailing newline, or not JSON) is dropped when the folder is opened and its case
  runs again; a case never appears twice (a duplicate index is refused on read).
* ``results.csv`` / ``results.parquet``, ``envelope_*.png``, ``summary.json`` — the
  report, rebuilt from ``cases.jsonl`` after every run.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from sim.campaign.plan import CampaignSpec

SPEC_FILE = "campaign.json"
CASES_FILE = "cases.jsonl"


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def read_spec(folder: Path) -> CampaignSpec | None:
    path = folder / SPEC_FILE
    if not path.exists():
        return None
    try:
        return CampaignSpec.model_validate_json(path.read_text())
    except ValueError as error:
        raise ValueError(f"{path}: not a campaign spec ({error})") from None


def differences(a: CampaignSpec, b: CampaignSpec) -> list[str]:
    """Fields in which two specs differ, as ``name: stored → given``."""
    da, db = a.comparable(), b.comparable()
    return [f"{k}: {da[k]!r} → {db.get(k)!r}" for k in da if da[k] != db.get(k)]


def open_campaign(folder: Path, spec: CampaignSpec) -> None:
    """Create ``folder`` with ``spec``, or check that the stored spec is the same one.
    A different spec is refused (``ValueError`` listing the differences); nothing changes."""
    stored = read_spec(folder)
    if stored is not None:
        diff = differences(stored, spec)
        if diff:
            raise ValueError(
                f"--out {str(folder)!r} holds a different campaign ({'; '.join(diff)}); "
                "use a new folder, or the same arguments to resume it"
            )
        return
    folder.mkdir(parents=True, exist_ok=True)
    _atomic_write(folder / SPEC_FILE, spec.model_dump_json(indent=2))


def load_cases(folder: Path) -> dict[int, dict[str, Any]]:
    """Finished cases by index. A torn last line is cut off the file (its case reruns)."""
    path = folder / CASES_FILE
    if not path.exists():
        return {}
    data = path.read_bytes()
    good_end = data.rfind(b"\n") + 1
    cases: dict[int, dict[str, Any]] = {}
    for n, line in enumerate(data[:good_end].splitlines(), start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as error:
            raise ValueError(f"{path}:{n}: not a JSON case record ({error})") from None
        index = record.get("index")
        if not isinstance(index, int):
            raise ValueError(f"{path}:{n}: case record without an integer index")
        if index in cases:
            raise ValueError(f"{path}:{n}: case {index} recorded twice")
        cases[index] = record
    if good_end < len(data):  # a torn record from an interrupted write
        with open(path, "r+b") as f:
            f.truncate(good_end)
            f.flush()
            os.fsync(f.fileno())
    return cases


class CaseLog:
    """Appends finished cases to ``cases.jsonl``, each durable (fsync) before return."""

    def __init__(self, folder: Path) -> None:
        self._f = open(folder / CASES_FILE, "a")  # noqa: SIM115 (closed by close())

    def append(self, record: dict[str, Any]) -> None:
        self._f.write(json.dumps(record, allow_nan=True, separators=(",", ":")) + "\n")
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> CaseLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_summary(folder: Path, summary: dict[str, Any]) -> Path:
    path = folder / "summary.json"
    _atomic_write(path, json.dumps(summary, indent=2, allow_nan=True, default=str))
    return path
