"""Campaigns end to end on a tiny physics scene (``helpers.TINY``, ~20 ms a case).

References: determinism of the plant (same scene + seed → same state, DESIGN.md "Time"),
so a case re-run alone, on another process or on a Dask worker must give the same record
bit for bit (JSON text of every value but the timing; the record includes a SHA-256 of
the final plant state); the folder is the only memory of a campaign, so an interrupted
one resumes without running a finished case again.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from sim.campaign import store
from sim.campaign.engine import build_spec, rerun_case, run_campaign
from sim.campaign.plan import case_seeds
from sim.campaign.runners import reproducible
from tests.sim.campaign.helpers import INTERRUPT_AT, RUN_LOG, SCENE, TINY, VARY

RUNS = 12
SEED = 2026


def _spec(runner: str = "sim.campaign.runners:physics_case", runs: int = RUNS):
    return build_spec(SCENE, VARY, runs=runs, seed=SEED, base_overrides=TINY, runner=runner)


def _records(folder: Path) -> dict[int, str]:
    """Reproducible part of every record, as canonical JSON text, by index."""
    return {
        i: json.dumps(reproducible(r), sort_keys=True) for i, r in store.load_cases(folder).items()
    }


@pytest.fixture(scope="module")
def serial(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    folder = tmp_path_factory.mktemp("serial")
    summary = run_campaign(_spec(), folder, workers=1, progress=False)
    return folder, summary


def test_serial_campaign_records_every_case(serial: tuple[Path, dict]) -> None:
    """12 cases: each recorded once with the seed derived from (S, i) and values inside
    the dispersions; slow approaches miss the target in 0.2 s, fast ones wrap it, so
    both outcomes occur; the report counts them and writes table and plots."""
    folder, summary = serial
    cases = store.load_cases(folder)
    assert sorted(cases) == list(range(RUNS))
    for i, r in cases.items():
        assert r["seed"] == case_seeds(SEED, i)[1]
        assert 0.0 <= r["params"]["target.spin_deg_s"] < 10.0
        assert 2.0 <= r["params"]["approach.speed_m_s"] < 20.0
        assert r["outcome"] in ("captured", "not_captured", "guard"), r["message"]
    outcomes = {r["outcome"] for r in cases.values()}
    assert {"captured", "not_captured"} <= outcomes
    k = sum(r["outcome"] == "captured" for r in cases.values())
    assert summary["ok"] and summary["success"]["captured"] == k
    lo, hi = summary["success"]["ci"]
    assert lo < k / RUNS < hi
    assert sum(summary["failure_causes"].values()) == RUNS - k
    for name in ("target.spin_deg_s", "approach.speed_m_s"):
        assert sum(b["cases"] for b in summary["envelope"][name]) == RUNS
        assert (folder / f"envelope_{name}.png").stat().st_size > 1000
    table = folder / "results.csv"
    if not table.exists():
        table = folder / "results.parquet"
    assert table.stat().st_size > 0
    if table.suffix == ".csv":
        assert len(table.read_text().splitlines()) == RUNS + 1


def test_a_case_rerun_alone_reproduces_bit_for_bit(serial: tuple[Path, dict], tmp_path) -> None:
    """Cases 0 and 7 re-run alone from the stored spec give identical records; a record
    altered in its last digit is reported as not reproduced (the check can fail)."""
    folder, _ = serial
    for i in (0, 7):
        out = rerun_case(folder, i)
        assert out["ok"] and out["reproduced"] and out["differences"] == []
    copy = tmp_path / "tampered"
    shutil.copytree(folder, copy)
    lines = (copy / store.CASES_FILE).read_text().splitlines()
    rec = json.loads(lines[7])
    rec["metrics"]["max_strain"] = float.fromhex(
        (lambda h: h[:-1] + ("1" if h[-1] != "1" else "2"))(rec["metrics"]["max_strain"].hex())
    )
    lines[7] = json.dumps(rec)
    (copy / store.CASES_FILE).write_text("\n".join(lines) + "\n")
    out = rerun_case(copy, rec["index"])
    assert not out["ok"] and out["differences"] == ["metrics", "metrics.max_strain"]


def test_local_processes_equal_serial(serial: tuple[Path, dict], tmp_path) -> None:
    """The same campaign on 2 worker processes: identical records, case for case."""
    folder, _ = serial
    summary = run_campaign(_spec(), tmp_path / "pool", workers=2, progress=False)
    assert summary["executor"] == "local processes (2)" and summary["ran_now"] == RUNS
    assert _records(tmp_path / "pool") == _records(folder)


def test_dask_cluster_equals_local(serial: tuple[Path, dict], tmp_path) -> None:
    """On a 2-process Dask LocalCluster on loopback (--scheduler): identical records."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None, silence_logs=40,
    ) as cluster:  # fmt: skip
        summary = run_campaign(
            _spec(), tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False
        )
    assert summary["executor"].startswith("dask tcp://127.0.0.1")
    assert summary["ran_now"] == RUNS
    assert _records(tmp_path / "dask") == _records(serial[0])


@pytest.mark.parametrize("workers", [1, 2])
def test_interrupted_campaign_resumes_each_case_once(
    serial: tuple[Path, dict], tmp_path, monkeypatch: pytest.MonkeyPatch, workers: int
) -> None:
    """A case runner raises KeyboardInterrupt at case 5 (once). The campaign stops with
    the finished cases on disk; the same call resumes; every case ran exactly once (the
    runner's own log) and the records equal the uninterrupted campaign's."""
    folder = tmp_path / "c"
    marker, log = tmp_path / "marker", tmp_path / "ran.log"
    marker.touch()
    monkeypatch.setenv(INTERRUPT_AT, f"{case_seeds(SEED, 5)[1]}:{marker}")
    monkeypatch.setenv(RUN_LOG, str(log))
    spec = _spec(runner="tests.sim.campaign.helpers:logging_case")
    with pytest.raises(KeyboardInterrupt, match="rerun the same command to resume"):
        run_campaign(spec, folder, workers=workers, progress=False)
    first = store.load_cases(folder)
    assert 0 < len(first) < RUNS and 5 not in first
    if workers == 1:
        assert sorted(first) == [0, 1, 2, 3, 4]
    summary = run_campaign(spec, folder, workers=workers, progress=False)
    assert summary["ok"] and summary["resumed_from_disk"] == len(first)
    assert summary["ran_now"] == RUNS - len(first)
    ran = [int(s) for s in log.read_text().split()]
    assert sorted(ran) == sorted(case_seeds(SEED, i)[1] for i in range(RUNS))  # once each
    assert _records(folder) == _records(serial[0])


def test_torn_record_reruns_and_other_arguments_are_refused(
    serial: tuple[Path, dict], tmp_path
) -> None:
    """A record cut short by a crash is dropped and only that case runs again; a rerun
    with other arguments into the folder is refused naming the difference, and nothing
    in the folder changes."""
    folder = tmp_path / "c"
    shutil.copytree(serial[0], folder)
    data = (folder / store.CASES_FILE).read_bytes()
    cut = data.rstrip(b"\n").rfind(b"\n") + 1
    (folder / store.CASES_FILE).write_bytes(data[: cut + 40])  # half of the last line
    summary = run_campaign(_spec(), folder, workers=1, progress=False)
    assert summary["ran_now"] == 1 and summary["resumed_from_disk"] == RUNS - 1
    assert _records(folder) == _records(serial[0])
    before = {p.name: p.read_bytes() for p in folder.iterdir() if p.suffix in (".json", ".jsonl")}
    with pytest.raises(ValueError, match=r"different campaign \(runs: 12 → 13\)"):
        run_campaign(_spec(runs=13), folder, workers=1, progress=False)
    other = build_spec(SCENE, VARY[:1], runs=RUNS, seed=SEED, base_overrides=TINY)
    with pytest.raises(ValueError, match="vary:"):
        run_campaign(other, folder, workers=1, progress=False)
    after = {p.name: p.read_bytes() for p in folder.iterdir() if p.suffix in (".json", ".jsonl")}
    assert after == before


def test_cli_campaign_rerun_and_bad_input(tmp_path, capsys: pytest.CaptureFixture) -> None:
    """``bolas campaign`` end to end: a 4-case run (exit 0), ``--case 2`` on the same
    command, ``--rerun DIR --case 2`` and its old spelling ``rerun DIR --case 2`` (with a
    deprecation warning) reproduce (exit 0); ``--rerun`` without ``--case`` or beside a
    spec option, a bad spec, and "rerun" as a scene are bad input (exit 2, named)."""
    from bolas.cli import main

    out = tmp_path / "cli"
    args = ["campaign", SCENE, "--vary", VARY[0], "--vary", VARY[1], "--runs", "4",
            "--seed", "9", "--workers", "1", "--set", json.dumps(TINY), "--out", str(out),
            "--quiet", "--json"]  # fmt: skip
    assert main(args) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["cases_done"] == 4 and result["success"]["cases"] == 4
    page = (out / "report.html").read_text()  # one row per case, plotly inline
    assert page.count("<tr><td>") == 4 and str(out / "report.html") in result["files"]
    assert main([*args, "--case", "2"]) == 0
    assert json.loads(capsys.readouterr().out)["reproduced"] is True
    assert main(["campaign", "--rerun", str(out), "--case", "2", "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["reproduced"] is True and "deprecated" not in captured.err
    assert main(["campaign", "rerun", str(out), "--case", "2", "--json"]) == 0  # old spelling
    captured = capsys.readouterr()
    assert json.loads(captured.out)["reproduced"] is True
    assert "deprecated" in captured.err and "--rerun DIR" in captured.err
    assert main(["campaign", "--rerun", str(out)]) == 2
    assert "--case I required" in capsys.readouterr().err
    assert main(["campaign", "--rerun", str(out), "--case", "2", "--runs", "3"]) == 2
    assert "the stored spec is used; drop --runs" in capsys.readouterr().err
    assert main(["campaign", "rerun", "--case", "2", "--out", str(out)]) == 2
    assert "'rerun' is not a scene" in capsys.readouterr().err
    bad = ["campaign", SCENE, "--vary", "target.spin_deg_s=uniform(10,0)", "--runs", "2",
           "--out", str(tmp_path / "bad")]  # fmt: skip
    assert main(bad) == 2
    err = capsys.readouterr().err
    assert "target.spin_deg_s=uniform(10,0)" in err and "low < high" in err
    assert not (tmp_path / "bad").exists()


def test_bench_runs_one_and_two_workers_identically(serial: tuple[Path, dict]) -> None:
    """``bolas bench campaign`` on the tiny scene: both rows measured, records equal."""
    from sim.campaign.bench import cases_per_minute

    out = cases_per_minute(runs=4, scene=SCENE, overrides=TINY)
    assert out["ok"] and out["identical_case_for_case"]
    assert [r["workers"] for r in out["results"]] == [1, 2]
    assert all(r["cases"] == 4 and r["cases_per_minute"] > 0 for r in out["results"])


def _campaign_args(out: Path, runs: int) -> list[str]:
    import sys

    return [sys.executable, "-m", "bolas.cli", "campaign", SCENE, "--vary", VARY[1],
            "--runs", str(runs), "--seed", "4", "--workers", "2", "--set", json.dumps(TINY),
            "--out", str(out), "--quiet", "--json"]  # fmt: skip


def _interrupt_after(args: list[str], log: Path, cases: int) -> tuple[int, str]:
    """Run ``args``, send SIGINT once ``cases`` lines are in ``log`` (or the run ended by
    itself); returns (exit status, stdout). The 600 s cap only guards against a hang."""
    import os
    import signal
    import subprocess
    import time

    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    cap = time.monotonic() + 600
    while proc.poll() is None and time.monotonic() < cap:
        if log.exists() and log.read_bytes().count(b"\n") >= cases:
            break
        time.sleep(0.05)
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGINT)
    stdout, _ = proc.communicate(timeout=600)
    return proc.returncode, stdout


def test_ctrl_c_on_the_command_then_resume(tmp_path: Path) -> None:
    """A real SIGINT to ``bolas campaign --workers 2`` (a subprocess): it exits 1 with the
    finished cases on disk; the same command resumes; every index 0..N-1 is recorded
    exactly once. On a busy machine the campaign may finish before the signal lands (then
    there is nothing to resume): that try is not the case under test, and the next one has
    four times the cases, so the test waits for the event it needs, not for a speed."""
    import subprocess

    for attempt, runs in enumerate((60, 240, 960)):
        out = tmp_path / f"sigint{attempt}"
        args = _campaign_args(out, runs)
        log = out / store.CASES_FILE
        status, stdout = _interrupt_after(args, log, 10)
        first = store.load_cases(out)
        if status == 0 and len(first) == runs:
            continue  # finished before the signal: try again with more cases
        break
    else:
        pytest.fail("every campaign finished before its SIGINT")
    assert status == 1, stdout
    assert json.loads(stdout)["interrupted"] is True
    assert 10 <= len(first) < runs
    done = subprocess.run(args, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["resumed_from_disk"] == len(first)
    assert summary["ran_now"] == runs - len(first)
    indices = [json.loads(line)["index"] for line in log.read_text().splitlines()]
    assert sorted(indices) == list(range(runs))
