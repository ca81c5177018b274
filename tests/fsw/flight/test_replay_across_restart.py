"""Recorded uplink replayed to the flight module after a restart (a new process) executes
nothing: the anti-replay state persists (``[keys] state_file``); lost state locks the
link until a resync with this boot's nonce."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]


def boot(state: Path, out: Path, traffic: Path | None = None) -> dict:
    args = [sys.executable, "-m", "tests.fsw.flight.replay_child", str(state), str(out)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    subprocess.run(args + ([str(traffic)] if traffic else []), cwd=ROOT, env=env,
                   check=True, timeout=300)  # fmt: skip
    return json.loads(out.read_text())


def test_replayed_pass_after_a_restart_executes_nothing(tmp_path: Path) -> None:
    """Pass 1 (first boot: locked, resync, disposal.ARM, arm + INFLATE) opens the valve.
    The same packets replayed to a new process on the same storage: 0 executed, all four
    refused as replays, the valve stays shut. Then the state files are corrupted: the
    module still boots, locked, says so in an event, and executes none of the replay."""
    state = tmp_path / "link_state"
    first = boot(state, tmp_path / "1.json")
    assert first["inflated"] and first["executed"] == 3
    assert "comms.LINK_RESYNC_REQUIRED" in first["events"]
    traffic = tmp_path / "traffic.json"
    traffic.write_text(json.dumps(first["traffic"]))

    second = boot(state, tmp_path / "2.json", traffic)
    assert second["executed"] == 0 and not second["inflated"]
    assert second["rejections"] == {"replayed": 4}
    assert "comms.LINK_STATE_RESTORED" in second["events"]

    for slot in (0, 1):
        state.with_name(f"{state.name}.{slot}").write_bytes(b"\xff" * 40)
    third = boot(state, tmp_path / "3.json", traffic)
    assert third["locked"] and third["executed"] == 0 and not third["inflated"]
    assert third["rejections"] == {"resync_required": 4}
    assert "comms.LINK_RESYNC_REQUIRED" in third["events"]
