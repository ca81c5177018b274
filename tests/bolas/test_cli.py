"""The front door's contract (DESIGN.md, command line): --json on every leaf, exit status 0/1/2."""

from __future__ import annotations

import argparse
import json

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
