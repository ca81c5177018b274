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

SHORT = {"coast_s": 8.0, "mapping_s": 10.0, "disposal_s": 2.0, "capture_timeout_s": 15.0,
         "max_s": 200.0, "plots": False}  # fmt: skip


def _fly(scene: str, **kw: Any) -> tuple[SitlRun, dict[str, Any]]:
    run = SitlRun(SitlConfig(scene=scene, **{**SHORT, **kw}), None, progress=False)
    return run, run.run()


def _visible_faces(run: SitlRun, min_fraction: float = 0.01) -> set[int]:
    """Target faces (0..5: +x −x +y −y +z −z in T) that some latched module's camera
    sees: ray-cast of the camera's depth image against the target, independent of the
    flight map (``sim.devices.models.raycast``); each return is put on the face whose
    plane it lies on (within 1 mm), and a face counts when at least ``min_fraction`` of
    the image lies on it (not a few pixels at a corner)."""
    import numpy as np
    from scipy.spatial.transform import Rotation

    from sim.devices.models.raycast import depth_image, depth_to_points

    cam = run.rigs[0].vision.p.camera
    h = 1.15 / 2.0
    faces: set[int] = set()
    tr, tq = run.plant.target_pose_I()
    for k in range(3):
        view = run.plant.view(k)
        depth = depth_image(cam, view.target_vertices_C_m(), 0.0, np.random.default_rng(0))
        pts_C = depth_to_points(cam, depth)
        if len(pts_C) == 0:
            continue
        r_I, R_IB = run.plant.module_pose(k)
        p_I = pts_C @ R_IB.T + r_I  # camera frame = body frame (boresight +z of B)
        p_T = Rotation.from_quat(tq).inv().apply(p_I - tr)
        for axis in range(3):
            on = np.abs(np.abs(p_T[:, axis]) - h) < 1e-3
            for face, side in ((2 * axis, p_T[:, axis] > 0), (2 * axis + 1, p_T[:, axis] < 0)):
                if np.count_nonzero(on & side) >= min_fraction * depth.size:
                    faces.add(face)
    return faces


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


def test_map_covers_the_faces_the_modules_see(flown: tuple[SitlRun, dict[str, Any]]) -> None:
    """The flight map (``mapping.FACE_COVERAGE`` of the three modules together) covers
    every target face that some latched module's camera sees (independent ray-cast), and
    on a face none sees it holds at most one edge row of cells (GRID = 8: 1/8 of the
    face; the pose noise of a few mm moves pixels at an edge across it) — a wrong pose
    would spread points over unseen faces; ``map_coverage`` in the summary is the best
    module's mapped fraction of all cells."""
    run, s = flown
    faces = _visible_faces(run)
    assert faces, "no camera sees the target"
    per_face = [0.0] * 6
    for h in run.modules:
        cov = h.core.telemetry.snapshot().get("mapping.FACE_COVERAGE") or [0.0] * 6
        per_face = [max(a, b or 0.0) for a, b in zip(per_face, cov, strict=True)]
    mapped = {i for i, c in enumerate(per_face) if c > 0.0}
    assert faces <= mapped, (faces, per_face)
    assert all(per_face[i] <= 1 / 8 for i in set(range(6)) - faces), (faces, per_face)
    assert s["map_coverage"] is not None and s["map_coverage"] > 0.0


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
