"""The front door's contract (DESIGN.md, command line): --json on every leaf, exit status 0/1/2."""

from __future__ import annotations

import argparse
import json
from typing import Any

import pytest

from bolas import cli


def _leaf_parsers(parser: argparse.ArgumentParser) -> list[argparse.ArgumentParser]:
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        return [parser]
    return [leaf for a in subs for child in a.choices.values() for leaf in _leaf_parsers(child)]


def test_every_leaf_command_takes_json() -> None:
    leaves = _leaf_parsers(cli.build_parser())
    assert leaves, "no commands registered"
    for leaf in leaves:
        assert any("--json" in a.option_strings for a in leaf._actions), leaf.prog


def test_json_result_is_the_only_stdout_and_ok_false_exits_1(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def register(top: argparse._SubParsersAction, bench: argparse._SubParsersAction) -> None:
        probe = top.add_parser("probe")
        probe.add_argument("--fail", action="store_true")
        probe.set_defaults(handler=lambda a: {"ok": not a.fail, "value": float("inf")})

    monkeypatch.setattr(
        cli.importlib,
        "import_module",
        lambda name: type("M", (), {"register": staticmethod(register)}),
    )
    monkeypatch.setattr(cli, "COMMAND_MODULES", ("probe",))
    assert cli.main(["probe", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == {"ok": True, "value": "inf"}
    assert cli.main(["probe", "--fail", "--json"]) == 1
    assert json.loads(capsys.readouterr().out)["ok"] is False


def test_bad_input_exits_2_with_the_message(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def register(top: argparse._SubParsersAction, bench: argparse._SubParsersAction) -> None:
        def bad(args: argparse.Namespace) -> None:
            raise ValueError("mass_kg = -1.0: must be > 0")

        top.add_parser("probe").set_defaults(handler=bad)

    monkeypatch.setattr(
        cli.importlib,
        "import_module",
        lambda name: type("M", (), {"register": staticmethod(register)}),
    )
    monkeypatch.setattr(cli, "COMMAND_MODULES", ("probe",))
    assert cli.main(["probe"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert "mass_kg = -1.0" in captured.err


def test_text_rendering_lays_rows_out_as_a_table() -> None:
    text = cli.render_text({"rows": [{"h_km": 400, "years": 1.5}, {"h_km": 800, "years": 120.25}]})
    lines = text.splitlines()
    assert lines[0] == "rows:"
    assert lines[1].split() == ["h_km", "years"]
    assert lines[3].split() == ["800", "120.25"]


def _walk(parser: argparse.ArgumentParser, path: str) -> list[tuple[str, argparse.Action]]:
    out = []
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, child in a.choices.items():
                out += _walk(child, f"{path} {name}")
        elif not isinstance(a, argparse._HelpAction):
            out.append((path, a))
    return out


def test_every_option_has_help_and_one_name_per_flag() -> None:
    """Help text on every option and positional of every command; the shared flags
    (-q/--quiet, -v/--verbose, --log-level, --json) on every leaf, and no second name
    for the same job (--no-progress is gone: -q is it)."""
    actions = _walk(cli.build_parser(), "bolas")
    missing = [f"{p}: {a.option_strings or a.dest}" for p, a in actions if not a.help]
    assert not missing, missing
    flags = {o for _, a in actions for o in a.option_strings}
    assert "--no-progress" not in flags
    for leaf in _leaf_parsers(cli.build_parser()):
        have = {o for a in leaf._actions for o in a.option_strings}
        assert {"-q", "--quiet", "-v", "--verbose", "--log-level", "--json"} <= have, leaf.prog


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == f"bolas {cli.version()}"


def test_a_closed_pipe_ends_quietly() -> None:
    """``bolas … | head``: the reader goes away; no traceback, exit 0."""
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "bolas", "completion", "bash"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.read(10)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 0, err
    assert "Traceback" not in err and "BrokenPipe" not in err


def test_completion_script_names_the_commands(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["completion", "bash"]) == 0
    script = capsys.readouterr().out
    assert "sitl" in script and "--log-level" in script and "complete" in script


def test_log_levels(tmp_path: Any, capsys: pytest.CaptureFixture[str]) -> None:
    """-q hides INFO on stderr, --log-level DEBUG shows debug; the log file in the output
    folder keeps everything."""
    import logging

    parser = cli.build_parser()
    args = parser.parse_args(["sitl", "--out", str(tmp_path / "o"), "-q"])
    assert cli.setup_logging(args) == tmp_path / "o" / "bolas.log"
    logging.getLogger("bolas.test").info("hello info")
    logging.getLogger("bolas.test").debug("hello debug")
    assert "hello" not in capsys.readouterr().err
    text = (tmp_path / "o" / "bolas.log").read_text()
    assert "hello info" in text and "hello debug" in text
    args = parser.parse_args(["sitl", "--out", str(tmp_path / "p"), "--log-level", "DEBUG"])
    cli.setup_logging(args)
    logging.getLogger("bolas.test").debug("shown")
    assert "shown" in capsys.readouterr().err
    cli.teardown_logging()


def test_progress_lines_in_a_pipe_with_eta() -> None:
    """Not a terminal: one whole line per interval, flushed; at a constant rate the ETA
    is the time the remaining work takes."""
    import io

    from sim.progress import Progress

    now = [0.0]
    stream = io.StringIO()
    bar = Progress(100.0, "s", "run", stream=stream, every_s=10.0, clock=lambda: now[0])
    for k in range(1, 51):  # 1 unit per wall second
        now[0] = float(k)
        bar.update(float(k))
    lines = stream.getvalue().splitlines()
    assert len(lines) == 5 and "\r" not in stream.getvalue()
    assert bar.eta_s() == pytest.approx(50.0)
    assert "50.0 %" in bar.line() and "ETA ~0:50" in bar.line()


def test_no_dead_logging_handler_after_in_process_commands(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Any
) -> None:
    """The CLI's main run twice in-process, each time with a captured stderr that is
    closed after it (as a test's capture is): each command's messages reach its own
    stderr and log file, and afterwards nothing writes to the closed streams: no
    "Logging error" on the real stderr, no handler of the CLI left on the root logger."""
    import io
    import logging
    import sys

    def register(top: argparse._SubParsersAction, bench: argparse._SubParsersAction) -> None:
        probe = top.add_parser("probe")
        probe.add_argument("--out", default=None)
        probe.set_defaults(handler=lambda a: logging.getLogger("bolas.probe").info("inside"))

    monkeypatch.setattr(
        cli.importlib,
        "import_module",
        lambda name: type("M", (), {"register": staticmethod(register)}),
    )
    monkeypatch.setattr(cli, "COMMAND_MODULES", ("probe",))
    real = io.StringIO()
    for k in range(2):
        captured = io.StringIO()
        monkeypatch.setattr(sys, "stderr", captured)
        assert cli.main(["probe", "--out", str(tmp_path / f"o{k}")]) == 0
        assert "inside" in captured.getvalue()
        captured.close()
        monkeypatch.setattr(sys, "stderr", real)
        logging.getLogger("bolas.later").warning("a message after the command")
        assert "inside" in (tmp_path / f"o{k}" / cli.LOG_FILE).read_text()
    assert "Logging error" not in real.getvalue()
    assert not [h for h in logging.getLogger().handlers if getattr(h, "_bolas", False)]
