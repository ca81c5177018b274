"""``--procedure``: a ground procedure runs over the radio-link emulator against the
flight software (authenticated TC up, housekeeping down)."""

from __future__ import annotations

from pathlib import Path

from sim.sitl.config import SitlConfig
from sim.sitl.runner import SitlRun

PROCEDURE = """
name = "safe-module-2"
description = "send module 2 to SAFE from the ground and see it in its housekeeping"

[[steps]]
action = "delay"
duration_s = 6.0

[[steps]]
action = "send"
module = 2
command = "modes.ENTER_SAFE"

[[steps]]
action = "wait"
module = 2
channel = "modes.MODE"
op = "=="
value = "SAFE"
timeout_s = 10.0
"""


def test_procedure_commands_a_module_over_the_link(tmp_path: Path) -> None:
    """The ground station signs TC[8,1] modes.ENTER_SAFE with module 2's key, the link
    emulator carries it, module 2's acceptor takes it and the mode changes; the
    procedure's wait step sees SAFE in module 2's downlinked housekeeping, and the other
    modules fly on."""
    proc = tmp_path / "safe.toml"
    proc.write_text(PROCEDURE)
    cfg = SitlConfig(start="latched", max_s=20.0, plots=False, procedure=proc)
    run = SitlRun(cfg, None, progress=False)
    s = run.run()
    report = s["ground"]["procedure"]
    assert report["ok"], report
    assert s["final_modes"]["2"] == "SAFE"
    assert s["final_modes"]["1"] != "SAFE" and s["final_modes"]["3"] != "SAFE"
    assert s["ground"]["uplinked_packets"]["2"] >= 1
