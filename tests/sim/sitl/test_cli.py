"""``bolas sitl``: bad input is exit 2 with a message naming the flag and the value."""

from __future__ import annotations

from pathlib import Path

import pytest

from bolas.cli import main


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--fault", "explode=1"], "unknown fault"),
        (["--fault", "lose-module=7@3"], "lose-module=ID@T"),
        (["--procedure", "/nonexistent/p.toml"], "--procedure"),
        (["--max-s", "-1"], "--max-s = -1.0"),
    ],
)
def test_bad_input_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], words: str
) -> None:
    """Exit status 2 (DESIGN.md command line) and the offending flag in the message; no
    run starts (nothing written to the output folder)."""
    out = tmp_path / "out"
    assert main(["sitl", "--out", str(out), "--quiet", *argv]) == 2
    assert words in capsys.readouterr().err
    assert not out.exists()


def test_harness_run_writes_outputs(tmp_path: Path) -> None:
    """A short latched harness run writes the summary, timeline, run log and archive, and
    reports the missing mission (harness) as a failed check (exit 1)."""
    out = tmp_path / "o"
    rc = main(["sitl", "--out", str(out), "--start", "latched", "--max-s", "2", "--harness",
               "--no-plots", "--quiet", "--json"])  # fmt: skip
    assert rc == 1
    for name in ("summary.json", "timeline.json", "run.log", "telemetry.sqlite"):
        assert (out / name).exists(), name
