"""Issue #5's fault rule, checked for every fault flag: the run never crashes, and each
module that is not lost either finishes the mission (latched, mapped, drag device
inflated) or ends in SAFE with the reason in its events.

Latched start with a short mapping (10 s) and watched disposal (2 s): the faults strike
during mapping, the flight software then carries out disposal on its own thresholds.
10 s of mapping cannot cover the target: coverage is not judged here (required 0).
The tether faults have their own SITL tests (``test_fdir.py``: they need the tether of a
deploy start).
"""

from __future__ import annotations

import pytest

from sim.sitl.config import SitlConfig, parse_fault
from sim.sitl.runner import SitlRun

FAULTS = [
    "wheel-stuck=1:0@3",
    "nozzle-stuck-open=2@2",
    "nozzle-dead=3",
    "battery-cell=1@1",
    "radio-outage=2-8",
    "lose-module=2@4",
]


@pytest.mark.parametrize("fault", FAULTS)
def test_each_fault_completes_the_mission_or_ends_in_safe_with_a_reason(fault: str) -> None:
    """Reference: issue #5's rule (and SPEC §1: the mission carries on with the modules
    left). A module that is not lost is inflated at the end, or in SAFE with its reason."""
    cfg = SitlConfig(
        start="latched", mapping_s=10.0, disposal_s=2.0, max_s=120.0, plots=False,
        faults=(parse_fault(fault),), required_coverage=0.0,
    )  # fmt: skip
    s = SitlRun(cfg, None, progress=False).run()
    assert len(s["faults"]) == 1 and s["faults"][0]["fault"].startswith(fault.split("@")[0])
    live = {1, 2, 3} - set(s["lost_modules"])
    if fault.startswith("lose-module"):
        assert s["lost_modules"] == [int(fault.split("=")[1].split("@")[0])]
    else:
        assert s["lost_modules"] == []
    for module in live:
        key = str(module)
        if s["final_modes"][key] == "SAFE":
            assert s["safe_reasons"].get(key), f"module {module} in SAFE without a reason"
        else:
            assert module in s["inflated_modules"], f"module {module} neither done nor SAFE"
    assert s["ok"], s["failures"]
    assert s["end_reason"].startswith("disposal complete") or s["safe_reasons"]
