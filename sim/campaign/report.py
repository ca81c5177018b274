"""The campaign report: results table (Parquet if pyarrow is installed, else CSV) and
envelope plots (matplotlib, Agg backend).

Table: one row per case, ordered by index — ``index``, ``seed``, one column per varied
name (``p:<name>``), ``outcome``, ``cause``, ``captured``, one column per metric
(``m:<metric>``), ``case_wall_s``, ``message``.

Plots: ``envelope_<name>.png`` per varied name — binned capture rate with its Wilson
interval against the value, the cases themselves as a rug coloured by outcome below; and
``scatter.png`` with the first two numeric names as axes, every case coloured by outcome.
"""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path
from typing import Any

OUTCOME_COLOURS = {
    "captured": "tab:green",
    "not_captured": "tab:orange",
    "guard": "tab:red",
    "invalid": "tab:gray",
    "exception": "black",
}


def rows(records: list[dict[str, Any]], names: list[str]) -> list[dict[str, Any]]:
    metric_names: list[str] = []
    for r in records:
        for k in r.get("metrics", {}):
            if k not in metric_names:
                metric_names.append(k)
    out = []
    for r in sorted(records, key=lambda r: r["index"]):
        row: dict[str, Any] = {"index": r["index"], "seed": r["seed"]}
        for n in names:
            row[f"p:{n}"] = r["params"].get(n)
        row.update(outcome=r["outcome"], cause=r.get("cause"), captured=r.get("captured"))
        for m in metric_names:
            row[f"m:{m}"] = r.get("metrics", {}).get(m)
        row["case_wall_s"] = r.get("timing", {}).get("case_wall_s")
        row["message"] = r.get("message")
        out.append(row)
    return out


def write_table(folder: Path, table: list[dict[str, Any]]) -> Path:
    """``results.parquet`` when pyarrow imports, else ``results.csv``."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        path = folder / "results.csv"
        with open(path, "w", newline="") as f:
            if table:
                writer = csv.DictWriter(f, fieldnames=list(table[0]))
                writer.writeheader()
                writer.writerows(table)
        return path
    path = folder / "results.parquet"
    pq.write_table(pa.Table.from_pylist(table), path)
    return path


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_")


def _numeric(values: list[Any]) -> bool:
    return all(
        isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in values
    )


def plot_envelopes(
    folder: Path, records: list[dict[str, Any]], envelopes: dict[str, list[dict[str, Any]]]
) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files: list[Path] = []
    for name, bins in envelopes.items():
        values = [r["params"].get(name) for r in records]
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        numeric = _numeric(values) and all("lo" in b for b in bins)
        if numeric:
            xs = [0.5 * (b["lo"] + b["hi"]) for b in bins]
            width = [b["hi"] - b["lo"] for b in bins]
        else:
            labels = [str(b["value"]) for b in bins]
            xs = list(range(len(bins)))
            width = [0.8] * len(bins)
            ax.set_xticks(xs, labels)
        shown = [i for i, b in enumerate(bins) if b["cases"]]
        rate = [bins[i]["rate"] for i in shown]
        err = [
            [bins[i]["rate"] - bins[i]["ci"][0] for i in shown],
            [bins[i]["ci"][1] - bins[i]["rate"] for i in shown],
        ]
        ax.bar([xs[i] for i in shown], rate, width=[width[i] * 0.9 for i in shown],
               color="tab:green", alpha=0.35, label="capture rate")  # fmt: skip
        ax.errorbar([xs[i] for i in shown], rate, yerr=err, fmt="o", color="tab:green",
                    capsize=3, label="95 % Wilson interval")  # fmt: skip
        for outcome, colour in OUTCOME_COLOURS.items():
            sel = [r for r in records if r["outcome"] == outcome]
            if not sel:
                continue
            if numeric:
                x = [r["params"][name] for r in sel]
            else:
                index = {str(b["value"]): i for i, b in enumerate(bins)}
                x = [index[str(r["params"][name])] for r in sel]
            ax.plot(x, [-0.06] * len(x), "|", color=colour, ms=10, label=outcome)
        ax.set_ylim(-0.12, 1.05)
        ax.set_xlabel(name)
        ax.set_ylabel("capture rate")
        ax.set_title(f"capture envelope vs {name} ({len(records)} cases)")
        ax.legend(fontsize=7, loc="best")
        fig.tight_layout()
        path = folder / f"envelope_{_safe(name)}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        files.append(path)
    numeric_names = [n for n in envelopes if _numeric([r["params"].get(n) for r in records])]
    if len(numeric_names) >= 2:
        a, b = numeric_names[:2]
        fig, ax = plt.subplots(figsize=(6.0, 5.0))
        for outcome, colour in OUTCOME_COLOURS.items():
            sel = [r for r in records if r["outcome"] == outcome]
            if sel:
                ax.scatter([r["params"][a] for r in sel], [r["params"][b] for r in sel],
                           s=14, color=colour, label=outcome)  # fmt: skip
        ax.set_xlabel(a)
        ax.set_ylabel(b)
        ax.set_title("cases by outcome")
        ax.legend(fontsize=7)
        fig.tight_layout()
        path = folder / "scatter.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        files.append(path)
    return files
