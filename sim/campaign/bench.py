"""Campaign throughput: cases per minute with 1 and 2 local workers, side by side.

The same campaign (same scene, dispersions and seed) runs into two fresh folders, once
serially and once on two worker processes; the two must agree case for case (checked).
Wall time includes each worker's start (interpreter, numba kernels loaded from cache).
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Any

VARY = ("target.spin_deg_s=uniform(0,10)", "approach.speed_m_s=uniform(1,20)")


def cases_per_minute(
    runs: int = 8,
    horizon_s: float | None = None,
    scene: str = "capture-spin",
    seed: int = 1,
    overrides: dict[str, Any] | None = None,
) -> dict[str, Any]:
    from sim.campaign.engine import build_spec, run_campaign
    from sim.campaign.runners import reproducible

    base = dict(overrides or {})
    if horizon_s is not None:
        base["horizon_s"] = horizon_s
    spec = build_spec(scene, list(VARY), runs=runs, seed=seed, base_overrides=base)
    rows, records = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, 2):
            folder = Path(tmp) / f"w{workers}"
            s = run_campaign(spec, folder, workers=workers, progress=False)
            lines = (folder / "cases.jsonl").read_text().splitlines()
            records[workers] = sorted(
                json.dumps(reproducible(json.loads(x)), sort_keys=True) for x in lines
            )
            rows.append(
                {
                    "workers": workers,
                    "cases": s["ran_now"],
                    "wall_s": s["wall_s"],
                    "cases_per_minute": s["cases_per_minute"],
                    "capture_rate": s["success"]["rate"],
                }
            )
    same = records[1] == records[2]
    return {
        "ok": same,
        "scene": scene,
        "vary": list(VARY),
        "horizon_s": horizon_s,
        "runs": runs,
        "results": rows,
        "speedup_2_over_1": rows[1]["cases_per_minute"] / rows[0]["cases_per_minute"],
        "identical_case_for_case": same,
        "command": f"bolas bench campaign --runs {runs} --scene {scene}"
        + ("" if horizon_s is None else f" --horizon {horizon_s}")
        + ("" if not overrides else f" --set '{json.dumps(overrides)}'"),
    }
