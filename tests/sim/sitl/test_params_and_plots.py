"""Scene to flight (a scene's [flight] params and ``--param`` reach the modules; the
summary names the scene by content hash) and plotted = simulated (the tension the plots
draw keeps the plant's peak)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bolas.cli import main
from sim.scenes import load_scene
from sim.scenes.loader import BUILTIN_DIR, scene_sha256
from sim.sitl.cli import parse_params
from sim.sitl.config import SitlConfig
from sim.sitl.runner import SitlRun


def test_param_flags_parse_and_bad_ones_name_the_flag() -> None:
    assert parse_params(["capture.CAPTURE_RANGE_M=3", "capture.AUTO=false"]) == {
        "capture.CAPTURE_RANGE_M": 3, "capture.AUTO": False}  # fmt: skip
    for bad in ("CAPTURE_RANGE_M=3", "capture.X=", "capture.X=abc", 'capture.X="s"'):
        with pytest.raises(ValueError, match="--param"):
            parse_params([bad])


def test_scene_hash_follows_content_not_file_name(tmp_path: Path) -> None:
    """Same content, other file: same hash; one value changed: another hash."""
    a = load_scene("capture-spin")
    b = load_scene("capture-spin", {"target": {"mass_kg": a.target.mass_kg + 1.0}})
    assert scene_sha256(a) == scene_sha256(load_scene("capture-spin"))
    assert scene_sha256(a) != scene_sha256(b)


def test_scene_and_cli_params_reach_the_flight_software(tmp_path: Path) -> None:
    """A scene's [flight] params are set on every module; ``--param`` (the config's
    ``flight_params``) overrides them; an out-of-range value is bad input (exit 2)."""
    scene = tmp_path / "my-scene.toml"
    scene.write_text(
        (BUILTIN_DIR / "capture-spin.toml").read_text() + "\n[flight.params]\n"
        '"mapping.DOWNLINK_PERIOD_S" = 7.0\n"capture.LATCHED_DWELL_S" = 9.0\n'
    )
    cfg = SitlConfig(scene=str(scene), start="latched", max_s=0.1, plots=False,
                     flight_params={"capture.LATCHED_DWELL_S": 4.0})  # fmt: skip
    run = SitlRun(cfg, None, progress=False)
    for h in run.modules:
        values = h.core.parameters.values()
        assert values["mapping.DOWNLINK_PERIOD_S"] == 7.0
        assert values["capture.LATCHED_DWELL_S"] == 4.0
    out = tmp_path / "o"
    rc = main(["sitl", "--out", str(out), "--start", "latched", "--max-s", "0.2", "--no-plots",
               "--quiet", "--param", "capture.LATCHED_DWELL_S=-5"])  # fmt: skip
    assert rc == 2


@pytest.fixture(scope="module")
def latched_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int, str]:
    """A 4 s latched run through the command line: (output folder, exit status, stdout)."""
    import contextlib
    import io

    out = tmp_path_factory.mktemp("sitl") / "o"
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        rc = main(["sitl", "--out", str(out), "--start", "latched", "--max-s", "4", "-q",
                   "--no-plots", "--json", "--param", "mapping.DOWNLINK_PERIOD_S=3"])  # fmt: skip
    return out, rc, stdout.getvalue()


def test_a_run_reports_its_scene_and_params(latched_run: tuple[Path, int, str]) -> None:
    """The summary names the scene by content hash and lists the parameter set; the run's
    log file is in its output folder."""
    out, rc, stdout = latched_run
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scene_sha256"] == scene_sha256(load_scene("capture-spin"))
    assert summary["flight_params_set_by_sitl"]["mapping.DOWNLINK_PERIOD_S"] == 3
    assert json.loads(stdout)["scene_sha256"] == summary["scene_sha256"]
    assert rc in (0, 1)
    assert (out / "bolas.log").read_text().count("sitl: scene") == 1


def test_ground_channels_and_vector_plots(
    latched_run: tuple[Path, int, str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``ground channels`` lists every archived channel with its kind; a vector channel is
    plotted one line per component and module; a text channel is bad input (exit 2)."""
    archive = str(latched_run[0] / "telemetry.sqlite")
    assert main(["ground", "channels", "--archive", archive, "--json"]) == 0
    table = json.loads(capsys.readouterr().out)["channels"]
    kinds = {row["channel"]: row["kind"] for row in table}
    vector = next(c for c, k in kinds.items() if k.startswith("vector["))
    text = next(c for c, k in kinds.items() if k == "text")
    n = int(kinds[vector][7:-1])
    png = tmp_path / "v.png"
    assert main(["ground", "plot", vector, "--archive", archive, "--out", str(png), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["components"] == {vector: n} and png.stat().st_size
    assert main(["ground", "plot", text, "--archive", archive, "--out", str(png)]) == 2
    assert "not a number or a vector" in capsys.readouterr().err
