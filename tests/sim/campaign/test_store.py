"""The case log as a decoder: a file cut at any byte (a crash mid-append) gives back
exactly the complete records before the cut, and is repaired so appends continue."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.campaign.store import CASES_FILE, CaseLog, load_cases

RECORDS = [{"index": i, "seed": 10 * i, "params": {"x": i / 3}, "outcome": "captured"}
           for i in range(6)]  # fmt: skip


@settings(deadline=None, max_examples=40)
@given(st.data())
def test_log_cut_anywhere_keeps_complete_records(tmp_path_factory, data) -> None:
    folder = tmp_path_factory.mktemp("log")
    with CaseLog(folder) as log:
        for r in RECORDS:
            log.append(r)
    raw = (folder / CASES_FILE).read_bytes()
    cut = data.draw(st.integers(0, len(raw)))
    (folder / CASES_FILE).write_bytes(raw[:cut])
    complete = raw[:cut].count(b"\n")
    cases = load_cases(folder)
    assert sorted(cases) == list(range(complete))
    assert all(cases[i] == RECORDS[i] for i in cases)
    with CaseLog(folder) as log:  # the repaired file takes the next record on its own line
        log.append(RECORDS[-1] | {"index": 99})
    assert sorted(load_cases(folder)) == [*range(complete), 99]


def test_a_duplicate_or_corrupt_record_is_refused(tmp_path: Path) -> None:
    """A case recorded twice, or a complete line that is not JSON, is an error naming
    the file and line (a resume must never guess)."""
    line = json.dumps(RECORDS[0])
    (tmp_path / CASES_FILE).write_text(f"{line}\n{line}\n")
    with pytest.raises(ValueError, match=r"cases.jsonl:2: case 0 recorded twice"):
        load_cases(tmp_path)
    (tmp_path / CASES_FILE).write_text(f"{line}\n{{oops\n")
    with pytest.raises(ValueError, match=r"cases.jsonl:2: not a JSON case record"):
        load_cases(tmp_path)
