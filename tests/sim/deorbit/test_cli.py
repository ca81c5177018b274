"""`bolas deorbit …` and `bolas budget …`: JSON contract and exit status 0/1/2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bolas import cli


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, object]:
    try:
        code = cli.main(argv)
    except SystemExit as exit_:  # argparse rejects choices/types with exit 2
        code = int(exit_.code or 0)
    out = capsys.readouterr().out
    return code, (json.loads(out) if out.strip() and "--json" in argv else out)


def test_lifetime_json_states_model_and_preset(capsys: pytest.CaptureFixture[str]) -> None:
    """The issue's contract: lifetime_years, ballistic_coefficient, atmosphere, activity."""
    code, data = _run(
        [
            "deorbit",
            "lifetime",
            "--mass",
            "4",
            "--area",
            "0.346",
            "--cd",
            "2.7",
            "--altitude",
            "500",
            "--atmosphere",
            "msis",
            "--activity",
            "high",
            "--json",
        ],
        capsys,
    )
    assert code == 0
    assert isinstance(data, dict)
    assert data["atmosphere"] == "msis" and data["activity"] == "high"
    assert data["ballistic_coefficient"] == pytest.approx(4.0 / (2.7 * 0.346))
    assert 0.0 < data["lifetime_years"] < 1.0


def test_lifetime_with_tether_is_shorter(capsys: pytest.CaptureFixture[str]) -> None:
    """With an EDT the reported lifetime is shorter than without (both reported)."""
    code, data = _run(
        [
            "deorbit",
            "lifetime",
            "--mass",
            "3.5",
            "--area",
            "0.01",
            "--cd",
            "2",
            "--altitude",
            "700",
            "--tether-length",
            "100",
            "--tether-current",
            "0.1",
            "--inclination",
            "51.6",
            "--json",
        ],
        capsys,
    )
    assert code == 0 and isinstance(data, dict)
    t = data["tether"]
    assert t["lifetime_years_with_tether"] < t["lifetime_years_without_tether"]
    assert t["lifetime_years_without_tether"] == pytest.approx(data["lifetime_years"])


def test_required_bc_and_area(capsys: pytest.CaptureFixture[str]) -> None:
    """required-bc reports kg/m², the model/preset, and the area that achieves it."""
    code, data = _run(
        [
            "deorbit",
            "required-bc",
            "--altitude",
            "700",
            "--years",
            "25",
            "--mass",
            "4",
            "--cd",
            "2.7",
            "--json",
        ],
        capsys,
    )
    assert code == 0 and isinstance(data, dict)
    assert data["units"] == "kg/m^2" and data["atmosphere"] == "exponential"
    assert data["required_area_m2"] == pytest.approx(
        4.0 / (2.7 * data["required_ballistic_coefficient"])
    )


def test_compare_writes_table_and_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """compare: 400-800 km rows for both configurations x 3 presets, and a PNG on disk."""
    code, data = _run(["deorbit", "compare", "--out", str(tmp_path), "--json"], capsys)
    assert code == 0 and isinstance(data, dict)
    rows = data["table"]
    assert [r["altitude_km"] for r in rows] == [400.0 + 50 * k for k in range(9)]
    assert len(rows[0]) == 1 + 2 * 3
    png = Path(data["plot"])
    assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(data["max_altitude_for_25_years"]) == 6


def test_budget_dv_default_is_spec_module(capsys: pytest.CaptureFixture[str]) -> None:
    code, data = _run(["budget", "dv", "--json"], capsys)
    assert code == 0 and isinstance(data, dict)
    assert data["delta_v_m_s"] == pytest.approx(0.278, abs=5e-4)


def test_budget_plan_shortfall_exits_1(capsys: pytest.CaptureFixture[str]) -> None:
    """A plan that runs out of propellant is a run that failed its check: ok false, exit 1."""
    code, data = _run(["budget", "dv", "--plan", "0.2,0.2", "--json"], capsys)
    assert code == 1 and isinstance(data, dict) and data["ok"] is False


@pytest.mark.parametrize(
    "argv",
    [
        "budget dv --m0 1.2 --mf 1.24",
        "budget dv --isp -0.6",
        "budget dv --isp nan",
        "budget dv --thrust inf",
        "budget dv --plan 0.1,abc",
        "budget dv --plan 0.1,-0.1",
        "deorbit lifetime --mass -4 --area 0.346 --cd 2.7 --altitude 500",
        "deorbit lifetime --mass 4 --area 0.346 --cd nan --altitude 500",
        "deorbit lifetime --mass 4 --area 0.346 --cd 2.7 --altitude 90",
        "deorbit lifetime --mass 4 --area 0.346 --cd 2.7 --altitude 500 --activity extreme",
        "deorbit lifetime --mass 4 --area 0.346 --cd 2.7 --altitude 500 --tether-length 100",
        "deorbit required-bc --altitude 700 --years -1",
        "deorbit required-bc --altitude 700 --years 25 --mass 4",
    ],
)
def test_bad_input_exits_2(argv: str, capsys: pytest.CaptureFixture[str]) -> None:
    """DESIGN.md: bad input → exit 2 with a message, nothing on stdout."""
    code, out = _run([*argv.split(), "--json"], capsys)
    assert code == 2
    assert out == ""
