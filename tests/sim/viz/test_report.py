"""The SITL report's map, crawl and link sections show the run's own facts: the 3D map
holds exactly the live modules' flight map points (target frame), the coverage and RMS
shown are summary.json's, the crawl and link tables are the summary's counters."""

from __future__ import annotations

import base64
import json
import re
from typing import Any

import numpy as np
import pytest

from sim.sitl.config import SitlConfig
from sim.sitl.map_truth import surface_samples
from sim.sitl.runner import SitlRun
from sim.viz.report import sitl_report

CRAWL = {"steps": [3, 0, 5], "edges_crossed": [1, 0, 2], "distance_m": [0.25, 0.0, 0.5],
         "grip_energy_j": [6.0, 0.0, 10.0]}  # fmt: skip


@pytest.fixture(scope="module")
def reported(tmp_path_factory: pytest.TempPathFactory) -> tuple[SitlRun, dict[str, Any], str]:
    """A 0.2 s latched run whose modules' maps are given true-surface points (a short run
    maps nothing), module 2 then lost; its summary and report page."""
    run = SitlRun(SitlConfig(scene="capture-spin", start="latched", max_s=0.2, plots=False),
                  None, progress=False)  # fmt: skip
    run.run()
    verts = np.asarray(run.plant.model.vertices, dtype=float)
    for k, h in enumerate(run.modules):
        h.obj.apps["mapping"].map.add(surface_samples(verts, 300 * (k + 1), seed=k))
    run.alive[1] = False
    summary = json.loads(json.dumps(run.summary(), default=str))  # as summary.json holds it
    summary["crawl"] = {**summary["crawl"], **CRAWL}
    page = sitl_report(run, summary, tmp_path_factory.mktemp("report") / "report.html")
    return run, summary, page.read_text()


def _decode(v: Any) -> np.ndarray:
    """A plotly trace array: a list, or ``{"dtype", "bdata"}`` (base64 of its bytes)."""
    if isinstance(v, dict):
        return np.frombuffer(base64.b64decode(v["bdata"]), dtype=np.dtype(v["dtype"]))
    return np.array([np.nan if x is None else x for x in v], dtype=float)


def _traces(page: str, div_id: str) -> list[dict[str, Any]]:
    """The data of the plotly figure drawn into ``div_id``, as the page holds it."""
    at = page.index(f'Plotly.newPlot(                        "{div_id}",')
    start = page.index("[", at)
    data, _ = json.JSONDecoder().raw_decode(page, start)
    return list(data)


def _value(page: str, attr: str) -> Any:
    m = re.search(rf"{attr}='([^']*)'", page)
    assert m, attr
    return json.loads(m.group(1).replace("&quot;", '"'))


def test_the_map_holds_exactly_the_live_modules_points(
    reported: tuple[SitlRun, dict[str, Any], str],
) -> None:
    run, summary, page = reported
    traces = _traces(page, "map3d")
    maps = {t["meta"]["module"]: t for t in traces if "meta" in t}
    assert set(maps) == {1, 3}  # module 2 is lost: its map is not the team's
    total = 0
    for mid, t in maps.items():
        want = run.modules[mid - 1].obj.apps["mapping"].map.points()
        got = np.column_stack([_decode(t[c]) for c in "xyz"])
        assert np.array_equal(got, want)
        total += len(want)
    assert total == summary["map"]["points"] > 0
    edges = next(t for t in traces if t["name"] == "true target")
    xyz = np.column_stack([_decode(edges[c]) for c in "xyz"])
    drawn = {tuple(p) for p in xyz[~np.isnan(xyz[:, 0])]}
    assert drawn == {tuple(v) for v in np.asarray(run.plant.model.vertices, dtype=float)}


def test_the_coverage_shown_is_summary_jsons(
    reported: tuple[SitlRun, dict[str, Any], str],
) -> None:
    _, summary, page = reported
    cov, rms = summary["map"]["coverage"], summary["map"]["rms_m"]
    assert cov > 0.0 and rms is not None
    assert _value(page, "id='map-coverage' data-value") == cov
    assert _value(page, "id='map-rms-m' data-value") == rms
    title = _layout_title(page, "map3d")
    assert f"true coverage {cov:.3f}" in title and f"RMS {1e3 * rms:.1f} mm" in title
    assert f"{summary['scene']} · seed {summary['seed']}" in title


def _layout_title(page: str, div_id: str) -> str:
    at = page.index(f'Plotly.newPlot(                        "{div_id}",')
    decoder = json.JSONDecoder()
    _, end = decoder.raw_decode(page, page.index("[", at))
    layout, _ = decoder.raw_decode(page, page.index("{", end))
    return str(layout["title"]["text"])


def test_crawl_and_link_tables_show_the_summarys_counters(
    reported: tuple[SitlRun, dict[str, Any], str],
) -> None:
    _, summary, page = reported
    for key, per_module in CRAWL.items():
        for k, value in enumerate(per_module):
            assert _value(page, f"data-key='crawl.{key}.{k + 1}' data-value") == value
    for m, both in summary["ground"]["links"].items():
        down = both["downlink"]
        lost = down["lost_random"] + down["lost_outage"]
        assert _value(page, f"data-key='link.downlink_sent.{m}' data-value") == down["sent"]
        assert (
            _value(page, f"data-key='link.downlink_delivered.{m}' data-value") == down["delivered"]
        )
        assert _value(page, f"data-key='link.downlink_lost.{m}' data-value") == lost
        rate = _value(page, f"data-key='link.downlink_rate_bps.{m}' data-value")
        assert rate == pytest.approx(8.0 * down["bytes_sent"] / summary["sim_s"])
        assert down["sent"] > 0
