"""Bad input through the real command line: exit 2, a message naming the file / field /
value, never a traceback — for every loader (scene, flight configuration, procedure, key
file, archive, parameter overrides) and the commands around them; a closed pipe is quiet."""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
from pathlib import Path

import pytest

from bolas import cli

ROOT = Path(__file__).resolve().parents[2]
GARBAGE = bytes(range(256)) * 4


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("bad")
    out = {
        "garbage": d / "garbage.bin",
        "badtoml": d / "bad.toml",
        "dir": d / "a_folder",
        "deep": d / "deep.toml",
        "flight_bad_bus": d / "flight_bus.toml",
        "flight_unknown": d / "flight_unknown.toml",
        "flight_group": d / "flight_group.toml",
        "scene_unknown": d / "scene_unknown.toml",
        "scene_nan": d / "scene_nan.toml",
        "proc_bad": d / "proc_bad.toml",
        "proc_empty": d / "proc_empty.toml",
        "weak_key": d / "weak.key",
        "short_key": d / "short.key",
        "open_key": d / "open.key",
        "good_key": d / "good.key",
        "nothex_key": d / "nothex.key",
        "text": d / "archive.txt",
        "plan_bad": d / "plan.toml",
        "proc_unknown": d / "proc_unknown.toml",
        "proc_module": d / "proc_module.toml",
        "proc_args": d / "proc_args.toml",
        "proc_time": d / "proc_time.toml",
    }
    out["garbage"].write_bytes(GARBAGE)
    out["badtoml"].write_text("[core\nmodule_id = = 1\n")
    out["dir"].mkdir()
    out["deep"].write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    out["flight_bad_bus"].write_text('[devices.imu]\nbus = "can7"\n')
    out["flight_unknown"].write_text("[nonsense]\nx = 1\n")
    out["flight_group"].write_text('[apps]\nadcs = "turbo"\n')
    out["scene_unknown"].write_text("not_a_field = 3\n")
    out["scene_nan"].write_text("horizon_s = nan\n")
    out["proc_bad"].write_text('[[step]]\naction = "explode"\n')
    out["proc_empty"].write_text("")
    send = 'name = "x"\n[[steps]]\naction = "send"\n'
    out["proc_unknown"].write_text(send + 'module = 1\ncommand = "no.SUCH_CMD"\n')
    out["proc_module"].write_text(send + 'module = 7\ncommand = "cmd.NOOP"\n')
    out["proc_args"].write_text(send + 'module = 1\ncommand = "modes.SET_MODE"\n'
                                'args = {mode = "WARP"}\n')  # fmt: skip
    out["proc_time"].write_text('name = "x"\n[[steps]]\naction = "delay"\nduration_s = "soon"\n')
    for name, text in (
        ("weak_key", "00" * 32),
        ("short_key", "ab" * 16),
        ("nothex_key", "zz" * 32),
        ("open_key", bytes(range(32)).hex()),
        ("good_key", bytes(range(32)).hex()),
    ):
        out[name].write_text(text + "\n")
        os.chmod(out[name], 0o600)
    os.chmod(out["open_key"], 0o644)
    out["text"].write_text("this is not an archive\n" * 10)
    out["plan_bad"].write_text('[[burn]]\ndv_m_s = "fast"\n')
    out["dictionary"] = d / "dictionary.json"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert cli.main(["fsw", "dictionary", "--json"]) == 0
    out["dictionary"].write_text(buf.getvalue())
    return out


def _cases(f: dict[str, Path], tmp: Path) -> list[tuple[list[str], str | tuple[str, ...]]]:
    g, b, dr = str(f["garbage"]), str(f["badtoml"]), str(f["dir"])
    dic = ["--dictionary", str(f["dictionary"])]
    key = str(f["good_key"])
    missing = str(tmp / "no_such_file.toml")
    return [
        # flight configuration loader
        (["fsw", "run", "--config", missing, "--check"], "no_such_file"),
        (["fsw", "run", "--config", g, "--check"], "garbage"),
        (["fsw", "run", "--config", b, "--check"], "bad.toml"),
        (["fsw", "run", "--config", dr, "--check"], "a_folder"),
        (["fsw", "run", "--config", str(f["deep"]), "--check"], ""),
        (["fsw", "run", "--config", str(f["flight_bad_bus"]), "--check"], "can7"),
        (["fsw", "run", "--config", str(f["flight_unknown"]), "--check"], "nonsense"),
        (["fsw", "run", "--config", str(f["flight_group"]), "--check"], "turbo"),
        (["fsw", "run"], "--config"),
        (["fsw", "run", "--config", missing, "--seconds", "abc"], "abc"),
        (["fsw", "run", "--config", missing, "--min-frames", "x"], "x"),
        # scene loader
        (["campaign", missing, "--runs", "2", "--out", str(tmp / "c4")], "no_such_file"),
        (["campaign", g, "--runs", "2", "--out", str(tmp / "c5")], "garbage"),
        (["campaign", str(f["scene_unknown"]), "--runs", "2", "--out", str(tmp / "c6")],
         "not_a_field"),
        (["campaign", "no-such-builtin-scene", "--runs", "2", "--out", str(tmp / "c7")],
         "no-such-builtin-scene"),
        # procedure loader
        (["ground", "procedure", missing], "no_such_file"),
        (["ground", "procedure", g], "garbage"),
        (["ground", "procedure", b], "bad.toml"),
        (["ground", "procedure", dr], "a_folder"),
        (["ground", "procedure", str(f["proc_bad"])], "explode"),
        (["ground", "procedure", str(f["deep"])], ""),
        # key files and commanding
        (["ground", "send", "--dry-run", *dic, "--key-file", str(f["weak_key"]), "1", "cmd.NOOP"],
         "distinct"),
        (["ground", "send", "--dry-run", *dic, "--key-file", str(f["short_key"]), "1", "cmd.NOOP"],
         "shorter"),
        (["ground", "send", "--dry-run", *dic, "--key-file", str(f["nothex_key"]), "1", "cmd.NOOP"],
         "not hex"),
        (["ground", "send", "--dry-run", *dic, "--key-file", str(f["open_key"]), "1", "cmd.NOOP"],
         "mode"),
        (["ground", "send", "--dry-run", *dic, "--key-file", missing, "1", "cmd.NOOP"],
         "no_such_file"),
        (["ground", "send", "--dry-run", *dic, "--key-file", dr, "1", "cmd.NOOP"], "a_folder"),
        (["ground", "send", "--dry-run", *dic, "--key-file", g, "1", "cmd.NOOP"], "garbage"),
        (["ground", "send", "--dry-run", *dic, "--key-file", key, "1", "no.SUCH_COMMAND"],
         "no.SUCH_COMMAND"),
        (["ground", "send", "--dry-run", *dic, "--key-file", key, "1", "modes.SET_MODE",
          "mode=WARP"], "WARP"),
        (["ground", "send", "--dry-run", *dic, "--key-file", key, "1", "disposal.ARM",
          "bogus=1"], "bogus"),
        (["ground", "send", "--dry-run", *dic, "99", "cmd.NOOP"], "99"),
        (["ground", "send", "--dry-run", *dic, "x", "cmd.NOOP"], "x"),
        (["ground", "send", "--dry-run", "--dictionary", g, "1", "cmd.NOOP"], "garbage"),
        (["ground", "send", "--dry-run", "--dictionary", missing, "1", "cmd.NOOP"],
         "no_such_file"),
        # archive readers
        (["ground", "tlm", "--archive", missing, "power.SOC"], "no_such_file"),
        (["ground", "tlm", "--archive", g, "power.SOC"], "garbage"),
        (["ground", "tlm", "--archive", str(f["text"]), "power.SOC"], "archive"),
        (["ground", "tlm", "--archive", dr, "power.SOC"], "a_folder"),
        (["ground", "events", "--archive", g], "garbage"),
        (["ground", "events", "--archive", missing], "no_such_file"),
        (["ground", "gaps", "--archive", g], "garbage"),
        (["ground", "export", "--archive", g, "--csv", str(tmp / "o.csv")], "garbage"),
        (["ground", "ingest", "--module", "1", "--archive", str(tmp / "a.db"), missing],
         "no_such_file"),
        (["ground", "ingest", "--module", "1", "--archive", str(tmp / "a.db"), dr], "a_folder"),
        (["ground", "ingest", *dic, "--module", "x", "--archive", str(tmp / "a.db"), g], "x"),
        (["ground", "xtce", "--dictionary", g, "--out", str(tmp / "x.xml")], "garbage"),
        (["ground", "keygen", "--out", str(ROOT / "keys_in_git")], "git"),
        # numbers out of range / not numbers
        (["deorbit", "lifetime", "--mass", "-1", "--area", "0.1", "--cd", "2.2",
          "--altitude", "500"], "mass"),
        (["deorbit", "lifetime", "--mass", "nan", "--area", "0.1", "--cd", "2.2",
          "--altitude", "500"], "mass"),
        (["deorbit", "lifetime", "--mass", "4", "--area", "0.1", "--cd", "2.2",
          "--altitude", "-5"], "altitude"),
        (["budget", "dv", "--plan", missing], "no_such_file"),
        (["budget", "dv", "--plan", g], "garbage"),
        (["campaign", "capture-still", "--vary", "nonsense", "--runs", "2",
          "--out", str(tmp / "c")], "nonsense"),
        (["campaign", "capture-still", "--runs", "2", "--set", "{not json",
          "--out", str(tmp / "c2")], "--set"),
        (["campaign", "capture-still", "--runs", "-3", "--out", str(tmp / "c3")], "-3"),
        (["sitl", "--out", str(tmp / "s"), "--fault", "gremlins@3"], "gremlins"),
        (["hil", "serve", "--config", g], "garbage"),
        (["hil", "serve", "--config", missing], "no_such_file"),
        # bolas sim run: scene file and option values
        (["sim", "run", missing], "no_such_file"),
        (["sim", "run", g], "garbage"),
        (["sim", "run", b], "bad.toml"),
        (["sim", "run", dr], "a_folder"),
        (["sim", "run", str(f["deep"])], "deep.toml"),
        (["sim", "run", str(f["scene_unknown"])], ("scene_unknown.toml", "not_a_field = 3")),
        (["sim", "run", str(f["scene_nan"])], ("scene_nan.toml", "horizon_s = nan")),
        (["sim", "run", "no-such-builtin-scene"], "no-such-builtin-scene"),
        (["sim", "run", "capture-still", "--horizon", "-1"], ("capture-still", "horizon_s = -1")),
        (["sim", "run", "capture-still", "--horizon", "nan"], "horizon_s = nan"),
        (["sim", "run", "capture-still", "--horizon", "abc"], "abc"),
        (["sim", "run", "capture-still", "--set", "{bad"], ("--set", "{bad")),
        (["sim", "run", "capture-still", "--set", '{"nope": 1}'], "nope = 1"),
        (["sim", "run", "capture-still", "--set", '{"integrator": {"dt_s": -1}}'],
         "integrator.dt_s = -1"),
        (["sim", "run", "capture-still", "--out", str(f["garbage"] / "x")], "garbage.bin"),
        # bolas sitl --procedure FILE (checked before the run) and option values
        (["sitl", "--out", str(tmp / "p1"), "--procedure", missing], "no_such_file"),
        (["sitl", "--out", str(tmp / "p2"), "--procedure", g], "garbage"),
        (["sitl", "--out", str(tmp / "p3"), "--procedure", b], "bad.toml"),
        (["sitl", "--out", str(tmp / "p4"), "--procedure", dr], ("a_folder", "folder")),
        (["sitl", "--out", str(tmp / "p5"), "--procedure", str(f["deep"])], "deep.toml"),
        (["sitl", "--out", str(tmp / "p6"), "--procedure", str(f["proc_bad"])], "explode"),
        (["sitl", "--out", str(tmp / "p7"), "--procedure", str(f["proc_unknown"])],
         ("proc_unknown.toml", "step 1", "no.SUCH_CMD")),
        (["sitl", "--out", str(tmp / "p8"), "--procedure", str(f["proc_module"])],
         ("proc_module.toml", "step 1", "module = 7")),
        (["sitl", "--out", str(tmp / "p9"), "--procedure", str(f["proc_args"])],
         ("proc_args.toml", "'mode' = 'WARP'")),
        (["sitl", "--out", str(tmp / "p10"), "--procedure", str(f["proc_time"])],
         ("proc_time.toml", "duration_s = 'soon'")),
        (["sitl", "--out", str(tmp / "p11"), "--seed", "-1"], "--seed = -1"),
        (["sitl", "--out", str(tmp / "p12"), "--max-s", "-5"], "--max-s = -5"),
        (["sitl", "--out", str(tmp / "p13"), "--required-coverage", "2"],
         "--required-coverage = 2"),
        (["sitl", str(f["scene_unknown"]), "--out", str(tmp / "p14")],
         ("scene_unknown.toml", "not_a_field = 3")),
    ]  # fmt: skip


def test_fifty_and_more_bad_inputs_exit_2_with_a_message(
    files: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cases = _cases(files, tmp_path)
    assert len(cases) >= 50
    wrong = []
    for argv, needle in cases:
        try:
            code = cli.main(argv)
        except SystemExit as exit_:  # argparse's own usage errors
            code = exit_.code
        except BaseException as error:  # a traceback would reach the user
            wrong.append((argv, f"raised {type(error).__name__}: {error}"))
            continue
        err = capsys.readouterr().err
        needles = (needle,) if isinstance(needle, str) else needle
        if code != 2 or "Traceback" in err or not all(n in err for n in needles):
            wrong.append((argv, code, err[-300:]))
    assert not wrong, "\n".join(map(str, wrong))


def test_a_closed_pipe_is_quiet() -> None:
    """``bolas fsw dictionary --json | head -c 10``: the reader leaves early; no traceback."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    args = [sys.executable, "-m", "bolas.cli", "fsw", "dictionary", "--json"]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=ROOT)
    assert proc.stdout is not None
    proc.stdout.read(10)
    proc.stdout.close()
    _, err = proc.communicate(timeout=120)
    assert b"Traceback" not in err and b"BrokenPipe" not in err, err.decode()[-500:]
