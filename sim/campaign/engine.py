"""Run a campaign into a folder (resuming what is there) and re-run single cases.

``build_spec`` turns command-line style arguments into a checked ``CampaignSpec``;
``run_campaign`` runs the cases not yet on disk and writes the report; ``rerun_case``
runs one case alone and compares it, bit for bit, with its record.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any, cast

from sim.campaign import stats, store
from sim.campaign.dispersion import grid_shape, parse_all
from sim.campaign.plan import DEFAULT_RUNNER, CampaignSpec, Plan, table_sha256
from sim.campaign.runners import execute_case, reproducible, resolve_runner
from sim.campaign.scene_paths import resolve


def build_spec(
    scene: str,
    vary: list[str],
    *,
    runs: int | None,
    seed: int | None,
    base_overrides: dict[str, Any] | None = None,
    runner: str = DEFAULT_RUNNER,
    folder: Path | None = None,
) -> CampaignSpec:
    """A checked spec. ``runs`` may be left out when every varied name is a grid (then
    one case per grid point). ``seed`` left out: the seed stored in ``folder`` (resume),
    else fresh entropy (recorded in the spec)."""
    import numpy as np

    from sim.scenes.loader import scene_dict

    dispersions = parse_all(list(vary))
    for d in dispersions:
        resolve(d.name)
    resolve_runner(runner)
    if runs is None:
        shape = grid_shape(dispersions)
        if not shape or len(shape) != len(dispersions):
            raise ValueError("--runs: required unless every --vary is a grid (then one per point)")
        runs = int(np.prod(shape))
    if runs < 1:
        raise ValueError(f"--runs: expected a positive number of cases, got {runs}")
    if seed is None:
        stored = store.read_spec(folder) if folder is not None else None
        seed = (
            stored.seed if stored is not None else int(cast(int, np.random.SeedSequence().entropy))
        )
    if seed < 0:
        raise ValueError(f"--seed: expected a non-negative integer, got {seed}")
    table = scene_dict(scene)
    spec = CampaignSpec(
        scene=str(scene),
        scene_sha256=table_sha256(table),
        scene_table=table,
        base_overrides=dict(base_overrides or {}),
        vary=[d.canonical() for d in dispersions],
        runs=runs,
        seed=seed,
        runner=runner,
    )
    Plan(spec).check()
    return spec


def _tasks(plan: Plan, skip: set[int]) -> Iterator[tuple[Any, ...]]:
    spec = plan.spec
    for i in range(spec.runs):
        if i not in skip:
            c = plan.case(i)
            yield (spec.runner, spec.scene_table, c.index, c.seed, c.params, c.overrides)


def run_campaign(
    spec: CampaignSpec,
    folder: Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run every case of ``spec`` not yet recorded in ``folder``, then write the report.

    ``workers``: local processes (default ``os.cpu_count()``; 1 runs in this process);
    ``scheduler``: a Dask scheduler address instead. Raises ``KeyboardInterrupt`` after
    recording the finished cases when interrupted (a rerun resumes)."""
    from sim.campaign import executors

    folder = Path(folder)
    store.open_campaign(folder, spec)
    done = store.load_cases(folder)
    stray = sorted(i for i in done if i >= spec.runs)
    if stray:
        log_path = folder / store.CASES_FILE
        raise ValueError(f"{log_path}: cases {stray[:5]} beyond --runs {spec.runs}")
    plan = Plan(spec)
    resumed = len(done)
    workers = workers or os.cpu_count() or 1
    if scheduler is not None:
        where = f"dask {scheduler}"
    elif workers == 1:
        where = "serial (this process)"
    else:
        where = f"local processes ({workers})"
    ran: list[int] = []
    t0 = time.perf_counter()
    bar = _progress(spec.runs, resumed, progress)
    interrupted = False
    with store.CaseLog(folder) as log:

        def sink(record: dict[str, Any]) -> None:
            log.append(record)
            done[record["index"]] = record
            ran.append(record["index"])
            bar.update(1)

        tasks = _tasks(plan, set(done))
        try:
            if scheduler is not None:
                executors.run_dask(tasks, sink, scheduler)
            elif workers == 1:
                executors.run_serial(tasks, sink)
            else:
                executors.run_local(tasks, sink, workers)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            bar.close()
    wall = time.perf_counter() - t0
    summary = report(spec, plan, folder, done)
    summary.update(
        ok=not interrupted and len(done) == spec.runs,
        interrupted=interrupted,
        executor=where,
        ran_now=len(ran),
        resumed_from_disk=resumed,
        wall_s=wall,
        cases_per_minute=60.0 * len(ran) / wall if ran and wall > 0 else None,
    )
    store.write_summary(folder, summary)
    if interrupted:
        raise KeyboardInterrupt(
            f"campaign interrupted: {len(done)} of {spec.runs} cases on disk in {folder}; "
            "rerun the same command to resume"
        )
    return summary


def _progress(total: int, initial: int, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(
        total=total, initial=initial, file=sys.stderr, disable=not enabled, unit="case",
        desc="campaign", dynamic_ncols=True,
    )  # fmt: skip


def report(
    spec: CampaignSpec, plan: Plan, folder: Path, done: dict[int, dict[str, Any]]
) -> dict[str, Any]:
    """Success rate, failure causes, envelopes, table and plots of the recorded cases."""
    from sim.campaign import report as rep

    records = [done[i] for i in sorted(done)]
    names = [d.name for d in plan.dispersions]
    envelopes = {n: stats.envelope(records, n) for n in names}
    files: list[Path] = []
    if records:
        files.append(rep.write_table(folder, rep.rows(records, names)))
        files += rep.plot_envelopes(folder, records, envelopes)
    out: dict[str, Any] = {
        "campaign": str(folder),
        "scene": spec.scene,
        "runner": spec.runner,
        "seed": spec.seed,
        "vary": spec.vary,
        "runs": spec.runs,
        "cases_done": len(records),
        "success": stats.success_rate(records),
        "outcomes": {o: sum(r["outcome"] == o for r in records) for o in _outcomes(records)},
        "failure_causes": stats.failure_causes(records),
        "envelope": envelopes,
        "files": [str(f) for f in files],
    }
    if records:
        from sim.viz.report import campaign_report

        out["files"].append(str(campaign_report(out, records, names, folder / "report.html")))
    return out


def _outcomes(records: list[dict[str, Any]]) -> list[str]:
    return sorted({r["outcome"] for r in records})


def _json(value: Any) -> str:
    return json.dumps(value, sort_keys=True, allow_nan=True)


def rerun_case(folder: Path, index: int, given: CampaignSpec | None = None) -> dict[str, Any]:
    """Run case ``index`` of the campaign in ``folder`` alone (in this process) and compare
    everything but timing with its record, bit for bit (JSON text of the values).

    ``ok``: the case reproduced (or was not recorded yet: then ``recorded`` is false)."""
    folder = Path(folder)
    spec = store.read_spec(folder)
    if spec is None:
        raise FileNotFoundError(f"{folder}: not a campaign folder (no {store.SPEC_FILE})")
    if given is not None:
        diff = store.differences(spec, given)
        if diff:
            raise ValueError(
                f"--out {str(folder)!r} holds a different campaign ({'; '.join(diff)})"
            )
    plan = Plan(spec)
    case = plan.case(index)
    fresh = execute_case(
        spec.runner, spec.scene_table, case.index, case.seed, case.params, case.overrides
    )
    old = store.load_cases(folder).get(index)
    out: dict[str, Any] = {
        "case": index,
        "seed": case.seed,
        "params": case.params,
        "outcome": fresh["outcome"],
        "cause": fresh["cause"],
        "recorded": old is not None,
    }
    if old is None:
        out["ok"] = True
        out["note"] = "case not recorded in this folder yet: nothing to compare"
        return out
    a, b = reproducible(old), reproducible(fresh)
    diffs = [k for k in a if _json(a[k]) != _json(b[k])]
    diffs += [
        f"metrics.{k}"
        for k in sorted(set(a["metrics"]) | set(b["metrics"]))
        if "metrics" in diffs and _json(a["metrics"].get(k)) != _json(b["metrics"].get(k))
    ]
    out.update(
        ok=not diffs,
        reproduced=not diffs,
        differences=diffs,
        compared=list(a),
        recorded_outcome=old["outcome"],
    )
    return out
