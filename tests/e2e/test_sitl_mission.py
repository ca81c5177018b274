"""End to end: the mission of SPEC.md §1 in the SITL — three flight instances on their
drivers and emulators, the phase-switching plant, the ground over the radio link.

Shortened for CPU (the default ``make sitl`` flies the full mission): 8 s of coast before
the scene's initial state, 10 s of mapping, 2 s of watched disposal.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from sim.sitl.config import SitlConfig, parse_fault
from sim.sitl.runner import SitlRun

pytestmark = pytest.mark.timeout(900)

# 10 s of mapping cannot cover the target: coverage is not judged here (required 0)
SHORT = {"coast_s": 8.0, "mapping_s": 10.0, "disposal_s": 2.0, "capture_timeout_s": 15.0,
         "max_s": 200.0, "plots": False, "required_coverage": 0.0}  # fmt: skip


def _fly(scene: str, **kw: Any) -> tuple[SitlRun, dict[str, Any]]:
    run = SitlRun(SitlConfig(scene=scene, **{**SHORT, **kw}), None, progress=False)
    return run, run.run()


@pytest.fixture(scope="module", params=["capture-still", "capture-spin"])
def flown(request: pytest.FixtureRequest) -> tuple[SitlRun, dict[str, Any]]:
    """One shortened mission per reference scene (shared by the tests below)."""
    return _fly(request.param)


def test_reference_scenes_latch_and_inflate(flown: tuple[SitlRun, dict[str, Any]]) -> None:
    """SPEC.md §3.6: the star captures the target in both reference scenes; then (§1)
    every module latches (gripper engaged in contact), goes through MAPPING to DISPOSAL
    and inflates its drag device (pressure at the verification threshold), and the
    ballistic coefficient falls (three ≈ 1 m drag devices), so the predicted lifetime
    (sim.deorbit) shortens."""
    _, s = flown
    assert s["captured"], s["end_reason"]
    assert s["latched_modules"] == [1, 2, 3]
    assert s["inflated_modules"] == [1, 2, 3]
    for m in ("1", "2", "3"):
        assert "MAPPING" in s["phases"][m] and "DISPOSAL" in s["phases"][m]
    assert s["ballistic_coefficient_after"] < 0.5 * s["ballistic_coefficient_before"]
    assert s["predicted_lifetime_years"] < s["predicted_lifetime_years_before"]
    assert s["ok"], s["failures"]


def test_the_map_lies_on_the_true_surface(flown: tuple[SitlRun, dict[str, Any]]) -> None:
    """The flight maps (no shape told: voxels of fused depth) judged against the true
    target by the SITL: the modules mapped something (not each: where a module latches
    with its camera turned away it sees nothing until it crawls), the points lie on the surface (RMS
    ≤ 1 cm, p95 ≤ 2 cm with the stated depth and pose noise; a wrong pose or frame would
    put them decimetres off), the true coverage is above 0 and the nominal mission raised
    no FDIR alarm."""
    _, s = flown
    m = s["map"]
    assert m["points"] > 0, m
    assert m["rms_m"] <= 0.01 and m["p95_m"] <= 0.02, m
    assert 0.0 < m["coverage"] <= 1.0
    assert s["fdir"]["detections"] == []


def test_the_sitl_overrides_no_flight_threshold(flown: tuple[SitlRun, dict[str, Any]]) -> None:
    """The mission flies on the flight software's own capture and ADCS thresholds: the SITL
    sets only the run's mapping time and the drag device's verification pressure."""
    _, s = flown
    assert set(s["flight_params_set_by_sitl"]) == {
        "capture.MAPPING_MAX_S", "disposal.MIN_PRESSURE_PA"
    }  # fmt: skip


def test_losing_a_module_during_approach() -> None:
    """SPEC.md §1: the loss of one module must not end the mission — module 2 lost in
    APPROACH, modules 1 and 3 still capture (latch) and de-orbit (inflate)."""
    _, s = _fly("capture-spin", faults=(parse_fault("lose-module=2@6"),))
    assert s["lost_modules"] == [2]
    assert set(s["latched_modules"]) >= {1, 3}
    assert set(s["inflated_modules"]) >= {1, 3}
    assert s["captured"]


def test_wheel_stuck_while_pointing_the_mission_still_completes() -> None:
    """Issue #5's fault rule where the wheels are in use (SEPARATION / APPROACH / CAPTURE
    point with them; the latched phases hold with the wheels idle): module 1's x wheel
    stuck from 5.5 s — every module still latches and inflates, none ends in SAFE."""
    _, s = _fly("capture-spin", faults=(parse_fault("wheel-stuck=1:0@5.5"),))
    assert s["faults"][0]["fault"].startswith("wheel-stuck=1:0")
    assert s["captured"]
    assert set(s["latched_modules"]) == {1, 2, 3} == set(s["inflated_modules"])
    assert not s["safe_reasons"]


def test_determinism_through_the_capture() -> None:
    """DESIGN.md Time: same scene + seed → identical summary and telemetry, through the
    coast, the hand-over and the first 0.8 s of the tethered capture (contacts, wrap,
    latches: the costly part)."""
    a = _fly("capture-spin", max_s=8.8)[1]
    b = _fly("capture-spin", max_s=8.8)[1]
    drop = ("wall_s", "real_time_factor")
    assert {k: v for k, v in a.items() if k not in drop} == {
        k: v for k, v in b.items() if k not in drop
    }


def test_plotted_tension_keeps_the_plant_peak(flown: tuple[SitlRun, dict[str, Any]]) -> None:
    """Plotted = simulated: the tension the plots draw (whole mission and capture window)
    peaks within 1 % of the plant's peak over every integration step (the kernels' strain
    maximum × EA), and not below the largest load-pin reading the flight software
    downlinked (a 1 Hz sample of the tension once plotted 0.10 N against 586 N)."""
    from sim.sitl.outputs import plotted_series

    run, s = flown
    plant_peak = run.plant.peak_tension_n()
    assert plant_peak == s["peak_tension_n"] and plant_peak > 1.0
    drawn = plotted_series(run)
    for peak in (drawn["tension_peak"].max(), drawn["capture"][:, 4].max()):
        assert abs(peak - plant_peak) <= 0.01 * plant_peak
    pin = [r["value"] for r in run.ground.archive.samples("capture.TENSION")]
    assert pin and max(pin) <= 1.01 * plant_peak
    assert drawn["tension"].max() >= 0.99 * max(pin)


CHROME_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                "--no-first-run", "--window-size=1200,900")  # fmt: skip
ARTIFACTS = Path(__file__).resolve().parents[2] / "out" / "test"


def _browser() -> Any:
    import shutil

    from selenium import webdriver

    chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
    assert chromium and driver, (
        "Debian chromium + chromium-driver missing: `make test` installs them"
    )
    opts = webdriver.ChromeOptions()
    for flag in CHROME_FLAGS:
        opts.add_argument(flag)
    opts.binary_location = chromium
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(options=opts, service=webdriver.ChromeService(executable_path=driver))


def test_report_in_a_real_browser(flown: tuple[SitlRun, dict[str, Any]], tmp_path: Path) -> None:
    """report.html in headless Chromium: renders with no console error, the replay steps
    (frame index and time advance, the drawn tether moves), and the peak tension shown is
    summary.json's; a screenshot is kept in out/test/."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    from sim.viz.report import sitl_report

    run, summary = flown
    page = sitl_report(run, summary, tmp_path / "report.html")
    text = page.read_text()
    assert "<script src" not in text and "<link " not in text  # everything inline
    browser = _browser()
    try:
        browser.get(page.as_uri())
        ready = "var d = document.getElementById('replay'); return !!(d && d._fullLayout);"
        WebDriverWait(browser, 120).until(lambda b: b.execute_script(ready))
        shown = browser.find_element(By.ID, "peak-tension-n")
        assert float(shown.get_attribute("data-value")) == summary["peak_tension_n"]
        assert float(shown.text) == pytest.approx(summary["peak_tension_n"], rel=1e-5)
        arm1_x = "return Array.from(document.getElementById('replay')._fullData[1].x)"
        x0 = browser.execute_script(arm1_x)
        t0 = browser.find_element(By.ID, "replay-time").text
        for _ in range(5):
            browser.find_element(By.ID, "replay-next").click()
        WebDriverWait(browser, 60).until(
            lambda b: b.find_element(By.ID, "replay-index").text == "5"
        )
        assert browser.find_element(By.ID, "replay-time").text != t0
        x5 = browser.execute_script(arm1_x)
        assert x5 != x0
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        shot = ARTIFACTS / f"report_{summary['scene']}.png"
        browser.save_screenshot(str(shot))
        fetched = browser.execute_script(
            "return performance.getEntriesByType('resource').map(e => e.name)"
        )
        assert fetched == [], fetched  # self-contained: the page loads nothing
        errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
        assert not errors, errors
    finally:
        browser.quit()
    assert shot.stat().st_size > 10_000
