"""The documentation works: every guide's code runs as written, every README example
runs, the procedure example passes the project's validator, and no link leaves the
repository."""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted((ROOT / "docs").rglob("*.md"))
PAGES = [p for p in (ROOT / "README.md", *DOCS, *sorted(ROOT.glob("*/README.md")),
                     *sorted(ROOT.glob("*/*/README.md")))
         if not any(part.startswith(".") or part in ("out", "build")
                    for part in p.relative_to(ROOT).parts)]  # fmt: skip
FENCE = re.compile(r"```(\w+)\n(.*?)```", re.S)


def blocks(page: Path, lang: str) -> list[str]:
    return [body for kind, body in FENCE.findall(page.read_text()) if kind == lang]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_link_leaves_the_repository(page: Path) -> None:
    """No web address, no path above the repository, every relative link resolves."""
    text = page.read_text()
    # loopback addresses (a local Yamcs) are this machine, not a link out of the repository
    assert not re.search(r"https?://(?!www\.w3\.org|127\.0\.0\.1|localhost)", text), "a web link"
    assert "../shared" not in text
    for target in re.findall(r"\]\(([^)#]+)", text):
        resolved = (page.parent / target).resolve()
        assert resolved.is_relative_to(ROOT) and resolved.exists(), target


def _run_guide(name: str) -> None:
    namespace: dict[str, object] = {"__name__": f"guide_{name}"}
    for code in blocks(ROOT / "docs" / "guides" / f"{name}.md", "python"):
        exec(compile(code, f"docs/guides/{name}.md", "exec"), namespace)


def test_add_a_device_guide() -> None:
    """The tutorial device (a second IMU on node 5) reads the plant's rate."""
    from drivers.registry import unregister_device

    try:
        _run_guide("add-a-device")
    finally:
        unregister_device("imu_aux")


def test_add_an_app_guide() -> None:
    """The tutorial app publishes the IMU rate magnitude at its configured rate."""
    from fsw.flight.apps import unregister_app

    try:
        _run_guide("add-an-app")
    finally:
        unregister_app("rate_watch")


def _procedure_example() -> str:
    import ground.procedures as procedures

    doc = procedures.__doc__ or ""
    start = doc.index("A procedure file::") + len("A procedure file::")
    lines = doc[start:].split("\n\nEvery step")[0].splitlines()
    return "\n".join(line[4:] for line in lines) + "\n"


def test_the_procedure_example_is_valid() -> None:
    """ground/procedures.py's example passes its own validator against the dictionary
    the flight software exports (real channel and command names, arguments)."""
    import tomllib

    from fsw.core.dictionary import Dictionary as FlightDictionary
    from fsw.flight import components
    from ground.dictionary import Dictionary
    from ground.procedures import check_procedure, parse_procedure

    proc = parse_procedure(tomllib.loads(_procedure_example()))
    dictionary = Dictionary.from_data(FlightDictionary(list(components())).export())
    assert check_procedure(proc, dictionary) == []
    assert len(proc.steps) == 6


def _shell(lines: list[str], cwd: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for line in lines:
        argv = shlex.split(line)
        out = None
        if ">" in argv:
            out = cwd / argv[argv.index(">") + 1]
            argv = argv[: argv.index(">")]
        assert argv[0] == "bolas", line
        r = subprocess.run([sys.executable, "-m", "bolas", *argv[1:]], cwd=cwd, env=env,
                           capture_output=True, text=True, timeout=600)  # fmt: skip
        assert r.returncode == 0, f"{line}: {r.stderr[-2000:]}"
        assert "Traceback" not in r.stderr, line
        if out is not None:
            out.write_text(r.stdout)


def _commands(page: Path) -> list[str]:
    return [ln.split("  #")[0].strip() for b in blocks(page, "sh") for ln in b.splitlines()
            if ln.startswith("bolas ")]  # fmt: skip


def test_readme_try_it_runs(tmp_path: Path) -> None:
    """Every command of the README's runnable blocks exits 0 (the keygen into a scratch
    folder); the other README and guide commands parse with the real command line."""
    (tmp_path / "inflate.toml").write_text(_procedure_example())
    lines = _commands(ROOT / "README.md")
    runnable = [ln for ln in lines if "~/" not in ln]
    _shell(runnable, tmp_path)
    assert (tmp_path / "out" / "try" / "rates.png").stat().st_size > 1000
    assert json.loads((tmp_path / "dictionary.json").read_text())["telemetry"]
    from bolas.cli import build_parser

    parser = build_parser()
    for page in (ROOT / "ground" / "README.md", *DOCS):
        for line in _commands(page):
            argv = shlex.split(line)[1:]
            cut = [i for i, tok in enumerate(argv) if tok in (">", "&&", "|", ";")]
            parser.parse_args(argv[: cut[0]] if cut else argv)


def test_write_a_scene_guide(tmp_path: Path) -> None:
    """The tutorial scene flies; the summary names it and its content hash, and its
    [flight] parameter reached the modules."""
    page = ROOT / "docs" / "guides" / "write-a-scene.md"
    (scene,) = blocks(page, "toml")
    (tmp_path / "tutorial.toml").write_text(scene)
    _shell(_commands(page), tmp_path)
    summary = json.loads((tmp_path / "out" / "tutorial" / "summary.json").read_text())
    assert summary["scene_name"] == "tutorial-heavy-spin"
    assert summary["flight_params_set_by_sitl"]["mapping.DOWNLINK_PERIOD_S"] == 5.0
    from sim.scenes import load_scene
    from sim.scenes.loader import scene_sha256

    assert summary["scene_sha256"] == scene_sha256(load_scene(tmp_path / "tutorial.toml"))
