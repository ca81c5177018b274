"""FDIR in the SITL: faults injected into the plant and emulators, detected by the flight
software over its real drivers, with the detection time measured (``summary["fdir"]``).

The runs stop in APPROACH (17 s of a 20 s coast: the wheels point and the tether is
tensioned there; the coast plant is cheap). Module 1's y wheel is the one the pointing
loop uses in this scene (its x wheel is never asked for torque here: a seized wheel that
nothing asks of cannot be told from a healthy one at rest).
"""

from __future__ import annotations

from typing import Any

import pytest

from sim.sitl.config import SitlConfig, parse_fault
from sim.sitl.runner import SitlRun

pytestmark = pytest.mark.timeout(900)

COAST = {"coast_s": 20.0, "max_s": 17.0, "plots": False}


def _fly(*faults: str) -> tuple[SitlRun, dict[str, Any]]:
    cfg = SitlConfig(faults=tuple(parse_fault(f) for f in faults), **COAST)  # type: ignore[arg-type]
    run = SitlRun(cfg, None, progress=False)
    return run, run.run()


def test_healthy_coast_raises_no_fdir_alarm() -> None:
    """No fault: no wheel isolated, no tether fault, nobody in SAFE (the false-alarm half;
    the whole default mission is checked the same way in the e2e tests)."""
    run, s = _fly()
    assert s["fdir"]["detections"] == []
    assert not s["safe_reasons"]
    assert all(not h.obj.apps["adcs"].isolated for h in run.modules)


def test_stuck_wheel_detected_within_10_s_and_isolated() -> None:
    """Module 1's y wheel seizes at 5.5 s (at rest, just after pointing began, while the
    loop still takes out the detumble residue): detected within 10 s, only that wheel is
    isolated, the module keeps pointing with the other two and the coils (no fallback, no
    SAFE), the other modules see nothing."""
    run, s = _fly("wheel-stuck=1:1@5.5")
    (f,) = s["fdir"]["faults"]
    assert f["detection_delay_s"] is not None and 0.0 < f["detection_delay_s"] <= 10.0, f
    adcs = [h.obj.apps["adcs"] for h in run.modules]
    assert adcs[0].isolated == {1} and not adcs[1].isolated and not adcs[2].isolated
    assert not any(a.wheels_failed for a in adcs)
    assert {d["module"] for d in s["fdir"]["detections"]} == {1}
    assert not s["safe_reasons"]


def test_tether_break_detected_within_1_s_and_safe() -> None:
    """Module 3's tether parts at 7.3 s in APPROACH: the next tensioning pulse is not seen
    at its load pin; SAFE with the reason within 1 s; the other modules carry on."""
    _, s = _fly("tether-break=3@7.3")
    (f,) = s["fdir"]["faults"]
    assert f["detection_delay_s"] is not None and f["detection_delay_s"] <= 1.0, f
    assert set(s["safe_reasons"]) == {"3"} and "tether break" in s["safe_reasons"]["3"]
    assert s["final_modes"]["1"] == s["final_modes"]["2"] == "APPROACH"


@pytest.mark.parametrize(("fault", "word"), [("tether-slack=2@7.3", "slack"),
                                              ("tether-snag=1@7.3", "over-tension")])  # fmt: skip
def test_tether_slack_and_snag_detected_and_safe(fault: str, word: str) -> None:
    """Slack from 7.3 s (the pin sees 5 % of each pulse): SAFE after three such pulses
    (≤ 2 s at one pulse per 0.5 s). Snag from 7.3 s (a held 950 N at the pin): SAFE on
    the second sample (≤ 0.3 s). The other modules carry on."""
    _, s = _fly(fault)
    (f,) = s["fdir"]["faults"]
    mid = fault.split("=")[1][0]
    limit = 2.0 if word == "slack" else 0.3
    assert f["detection_delay_s"] is not None and f["detection_delay_s"] <= limit, f
    assert set(s["safe_reasons"]) == {mid} and word in s["safe_reasons"][mid]
