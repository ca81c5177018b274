"""Running the bench server and the flight software as separate OS processes.

``netns()``: a network namespace with only ``lo`` up and a route for 224.0.0.0/4 on it,
so python-can ``udp_multicast`` traffic never leaves the machine (deleted on exit, also
on failure). ``bench_process`` / ``flight_process``: the two processes, each started
with ``ip netns exec NS`` when a namespace is given.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "sim" / "bench" / "configs"
BOLAS = str(Path(sys.executable).parent / "bolas")
KEY_HEX = bytes(range(90, 122)).hex()
_counter = itertools.count()


class NetnsUnavailableError(RuntimeError):
    """A namespace command failed (message: the command and its error)."""


def _ip(*args: str) -> None:
    cmd = ["ip", *args]
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired) as error:
        raise NetnsUnavailableError(f"`{' '.join(cmd)}` failed: {error}") from error
    if r.returncode != 0:
        raise NetnsUnavailableError(f"`{' '.join(cmd)}` failed: {r.stderr.strip()}")


@contextlib.contextmanager
def netns() -> Iterator[list[str]]:
    """A loopback-only namespace; yields the command prefix ``ip netns exec NS``."""
    name = f"bolas-hil-{os.getpid()}-{next(_counter)}"
    _ip("netns", "add", name)
    try:
        _ip("-n", name, "link", "set", "lo", "up")
        _ip("-n", name, "route", "add", "224.0.0.0/4", "dev", "lo")
        yield ["ip", "netns", "exec", name]
    finally:
        subprocess.run(["ip", "netns", "del", name], capture_output=True, timeout=10)


def wait_for_file(path: Path, proc: subprocess.Popen[Any], timeout_s: float = 20.0) -> Any:
    """The JSON in ``path`` once it exists (the bench writes it atomically)."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if path.exists():
            return json.loads(path.read_text())
        if proc.poll() is not None:
            _, err = proc.communicate()
            raise AssertionError(f"bench exited early ({proc.returncode}): {err[-3000:]}")
        time.sleep(0.05)
    raise AssertionError(f"bench did not write {path} within {timeout_s} s")


@contextlib.contextmanager
def bench_process(
    config: Path, tmp: Path, prefix: list[str], template: Path | None = None, cap_s: float = 60.0
) -> Iterator[dict[str, Any]]:
    """``bolas hil serve`` running; yields ``{"ports": …, "flight_toml": …, "proc": …}``.
    On exit: SIGTERM, wait, and ``result["truth"]`` (the truth file) is filled in."""
    ports, truth = tmp / "ports.json", tmp / "truth.json"
    cmd = [*prefix, BOLAS, "hil", "serve", "--config", str(config), "--ports-out", str(ports),
           "--truth-out", str(truth), "--seconds", str(cap_s), "--json"]  # fmt: skip
    flight_toml = tmp / "flight.toml"
    if template is not None:
        cmd += ["--flight-template", str(template), "--flight-out", str(flight_toml)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    result: dict[str, Any] = {"proc": proc, "flight_toml": flight_toml}
    try:
        result["ports"] = wait_for_file(ports, proc)
        yield result
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        try:
            out, err = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate()
        result["stdout"], result["stderr"] = out, err
        if truth.exists():
            result["truth"] = json.loads(truth.read_text())


def flight_process(
    flight_toml: Path,
    tmp: Path,
    prefix: list[str],
    seconds: float,
    params: dict[str, Any],
    min_frames: int = 0,
) -> dict[str, Any]:
    """Run the flight software (``bolas fsw run``, its own process) to the end; its
    telemetry report (``--telemetry-out``), with ``wall_s`` added."""
    out = tmp / "telemetry.json"
    cmd = [*prefix, sys.executable, "-m", "bolas", "fsw", "run", "--config", str(flight_toml),
           "--seconds", str(seconds), "--min-frames", str(min_frames),
           "--telemetry-out", str(out)]  # fmt: skip
    for k, v in params.items():
        cmd += ["--param", f"{k}={json.dumps(v)}"]
    env = {**os.environ, "BOLAS_KEY_1": KEY_HEX}
    t0 = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=seconds + 600)
    wall = time.monotonic() - t0
    assert r.returncode == 0, f"flight process failed ({r.returncode}): {r.stderr[-3000:]}"
    data: dict[str, Any] = json.loads(out.read_text())
    data["wall_s"] = wall
    return data


#: parameters of the flight run: SEPARATION → APPROACH after 3 s (no tension sensor)
SCENE_PARAMS = {"capture.SEPARATION_MAX_S": 3.0}


def fly(
    tmp: Path, bench: str, flight: str, seconds: float, min_frames: int = 0
) -> tuple[dict[str, Any], dict[str, Any]]:
    """One HIL run in a fresh namespace: the bench of ``configs/<bench>``, the flight
    software on ``configs/<flight>`` for ``seconds``; returns (truth, flight telemetry).
    Raises ``NetnsUnavailableError`` when the namespace cannot be made."""
    with netns() as prefix, bench_process(CONFIGS / bench, tmp, prefix, CONFIGS / flight) as b:
        f = flight_process(b["flight_toml"], tmp, prefix, seconds, SCENE_PARAMS, min_frames)
    assert "truth" in b, f"bench wrote no truth: {b.get('stderr', '')[-3000:]}"
    return b["truth"], f
