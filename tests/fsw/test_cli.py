"""`bolas fsw dictionary` and `bolas bench scheduler` through the front door."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bolas import cli


def test_fsw_dictionary_json(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """The command prints the dictionary as JSON (only JSON on stdout) and writes --out."""
    out = tmp_path / "dict.json"
    assert cli.main(["fsw", "dictionary", "--json", "--out", str(out)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {"commands", "telemetry", "events", "parameters", "crc32"} <= set(data)
    assert json.loads(out.read_text()) == data
    assert any(c["name"] == "cmd.NOOP" for c in data["commands"])


def test_bench_scheduler_short_run(capsys: pytest.CaptureFixture[str]) -> None:
    """A short benchmark run reports every documented figure (values > 0)."""
    argv = ["bench", "scheduler", "--json", "--seconds", "0.2", "--tasks", "10"]
    assert cli.main([*argv, "--frames", "50"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["dispatch_us"]["median"] > 0 and r["dispatch_us"]["p99"] > 0
    assert r["asyncio_dispatch_us"]["median"] > 0
    assert r["ratio_vs_asyncio"] == pytest.approx(
        r["dispatch_us"]["median"] / r["asyncio_dispatch_us"]["median"]
    )
    assert {"p50", "p99", "max"} <= set(r["jitter_us"]) and r["jitter_us"]["frames"] >= 5


def test_bench_scheduler_rejects_bad_seconds() -> None:
    """--seconds 0 is bad input: exit status 2."""
    assert cli.main(["bench", "scheduler", "--seconds", "0"]) == 2
