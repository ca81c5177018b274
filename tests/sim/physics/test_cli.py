"""`bolas sim run`: summary fields, exit codes (0 ok, 1 guard stop, 2 bad input)."""

from __future__ import annotations

import json
from pathlib import Path

from bolas.cli import main


def test_run_summary_and_outputs(tmp_path: Path, capsys) -> None:
    """Reference: the issue's required summary keys; --out writes PNG snapshots, the
    tension and energy plots and a GIF."""
    rc = main(["sim", "run", "tether-free", "--horizon", "0.002", "--json", "--out", str(tmp_path)])
    data = json.loads(capsys.readouterr().out)
    assert rc == 0 and data["ok"] is True
    for key in (
        "captured", "sim_s", "wall_s", "steps", "integrator", "dt_s", "max_penetration_m",
        "max_strain", "energy", "left_out",
    ):  # fmt: skip
        assert key in data
    assert data["steps"] == 1000 and data["integrator"] == "symplectic_euler"
    names = {Path(f).name for f in data["files"]}
    assert {"tension.png", "energy.png", "capture.gif", "report.html"} <= names
    page = (tmp_path / "report.html").read_text()
    assert f"id='peak-tension-n' data-value='{json.dumps(data['peak_tension_n'])}'" in page
    assert sum(n.startswith("snapshot_") for n in names) >= 2
    assert all((tmp_path / n).stat().st_size > 0 for n in names)


def test_guard_stop_exits_1_with_message(capsys) -> None:
    """Reference: DESIGN.md errors — a guard stop is a failed run (exit 1) whose message
    names cause, time and point; no traceback."""
    rc = main(
        ["sim", "run", "tether-snap", "--json", "--set", '{"initial": {"radial_speed_m_s": 60}}']
    )
    data = json.loads(capsys.readouterr().out)
    assert rc == 1 and data["ok"] is False
    assert data["error"]["cause"] == "strain" and "t = " in data["message"]


def test_bad_input_exits_2(capsys) -> None:
    """Reference: DESIGN.md — bad input exits 2 with the field named."""
    assert main(["sim", "run", "tether-snap", "--set", '{"integrator": {"dt_s": 1e-4}}']) == 2
    assert "integrator.dt_s" in capsys.readouterr().err
    assert main(["sim", "run", "tether-snap", "--set", '{"tether": {"nodes_per_arm": 0}}']) == 2
    assert "nodes_per_arm" in capsys.readouterr().err


def test_progress_with_eta_and_quiet(tmp_path: Path, capsys) -> None:
    """Progress on stderr while the plant runs: whole lines (no carriage return off a
    terminal), done/total in simulated seconds, an ETA, the last at 100 %; stdout holds
    the JSON alone; ``-q`` writes nothing on stderr. ``wall_s`` is the whole command
    (compile, kernel warm-up, run and outputs), as summary.json says."""
    out = tmp_path / "o"
    argv = ["sim", "run", "tether-free", "--horizon", "0.2", "--progress-every", "0.05", "--json"]
    few = '{"output": {"samples": 60, "snapshots": 1, "gif_frames": 2}}'  # quick outputs
    assert main([*argv, "--out", str(out), "--set", few]) == 0
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    lines = [ln for ln in captured.err.splitlines() if ln.startswith("sim run ")]
    assert "\r" not in captured.err and len(lines) >= 2, captured.err
    assert all("/0.2 sim s" in ln and "ETA ~" in ln for ln in lines)
    assert "100.0 %" in lines[-1] and "100.0 %" not in lines[0]  # lines during the run
    wall = data["wall"]
    parts = wall["compile_s"] + wall["warm_up_s"] + wall["run_s"] + wall["outputs_s"]
    assert wall["integrate_s"] <= wall["run_s"] and wall["outputs_s"] > 0.0
    assert parts <= data["wall_s"] <= parts + 0.05
    assert json.loads((out / "summary.json").read_text())["wall_s"] == data["wall_s"]
    assert main([*argv, "-q"]) == 0
    assert capsys.readouterr().err == ""


def test_progress_reaches_a_pipe_while_running() -> None:
    """In a pipe, a progress line is readable while the run still goes (flushed per
    line, not held in a buffer until the end)."""
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "bolas.cli", "sim", "run", "tether-free", "--horizon", "3",
           "--progress-every", "0.2"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stderr is not None
        line = ""
        while not line.startswith("sim run "):
            line = proc.stderr.readline()
            assert line, "stderr closed before any progress line"
        assert "ETA ~" in line and "100.0 %" not in line  # written during the run
        assert proc.poll() is None
    finally:
        proc.kill()
        proc.wait()
