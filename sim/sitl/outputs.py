"""What a SITL run writes: ``summary.json``, ``timeline.json`` (phases per module, plant
switches, faults), ``run.log``, the ground archive ``telemetry.sqlite`` (written by the
run), ``report.html`` (``sim.viz.report``: everything below in one self-contained page
with a 3D replay), PNG plots and a short GIF of the capture.

Ballistic coefficient after disposal *(assumed areas)*: the target tumbles, so its mean
projected area is a quarter of its surface (Cauchy's formula for a convex body), with
C_D = 2.2; each inflated drag device adds π (D/2)² with D = 1 m (SPEC.md §2) and C_D =
2.7 (SPEC.md §4 table): b_c = m_total / Σ C_D,i A_i. Lifetime: ``sim.deorbit.lifetime``
at the scene's altitude, exponential atmosphere, moderate activity.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from sim.sitl.runner import SitlRun

TARGET_CD = 2.2
DEVICE_CD = 2.7
DEVICE_DIAMETER_M = 1.0


def _target_surface_m2(vertices: np.ndarray) -> float:
    from scipy.spatial import ConvexHull

    return float(ConvexHull(vertices).area)


def ballistic(run: SitlRun, inflated: list[int]) -> dict[str, Any]:
    """Ballistic coefficients before/after and predicted lifetimes (see module doc)."""
    from sim.deorbit.atmosphere import get_atmosphere
    from sim.deorbit.lifetime import lifetime_years

    m = run.plant.model
    N = m.n_nodes
    mass = float(m.target_mass + m.mass[N:].sum() + m.mass[:N].sum())
    cda_target = TARGET_CD * _target_surface_m2(m.vertices) / 4.0
    cda_dev = DEVICE_CD * math.pi * (DEVICE_DIAMETER_M / 2.0) ** 2
    before = mass / cda_target
    after = mass / (cda_target + len(inflated) * cda_dev)
    atm = get_atmosphere("exponential", "moderate")
    alt = run.scene.atmosphere.altitude_m
    return {
        "total_mass_kg": mass,
        "ballistic_coefficient_before": before,
        "ballistic_coefficient_after": after,
        "predicted_lifetime_years_before": float(lifetime_years(alt, before, atm)),
        "predicted_lifetime_years": float(lifetime_years(alt, after, atm)),
        "lifetime_basis": f"sim.deorbit.lifetime, circular orbit at {alt / 1e3:g} km, "
        f"exponential atmosphere (moderate); target C_D {TARGET_CD} × mean area "
        f"{cda_target / TARGET_CD:.3f} m², {len(inflated)} drag device(s) C_D {DEVICE_CD} × "
        f"{cda_dev / DEVICE_CD:.3f} m²",
    }


def write_outputs(run: SitlRun, summary: dict[str, Any]) -> None:
    """Everything into ``run.out``."""
    out = run.out
    assert out is not None
    timeline = {
        "phases": summary["phases"],
        "mode_changes": run.mode_log,
        "plant_switches": run.plant.switches,
        "faults": run.fault_log,
        "end": {"t_s": run.t, "reason": run.end_reason},
    }
    (out / "timeline.json").write_text(json.dumps(timeline, indent=2, default=str))
    (out / "run.log").write_text("\n".join(run.log) + "\n")
    if run.cfg.plots:
        from sim.viz.report import sitl_report

        files = plots(run, out)
        summary["plots"] = files
        summary["report"] = str(sitl_report(run, summary, out / "report.html"))
    (out / "summary.json").write_text(json.dumps(_plain(summary), indent=2))


def _plain(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    if hasattr(v, "tolist"):
        return v.tolist()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def version() -> str:
    """The installed bolas version (for titles)."""
    from importlib import metadata

    try:
        return metadata.version("bolas")
    except metadata.PackageNotFoundError:
        return "0+unknown"


def title(run: SitlRun) -> str:
    """``scene · seed · bolas version`` for plot titles."""
    return f"{run.cfg.scene} · seed {run.cfg.seed} · bolas {version()}"


def plotted_series(run: SitlRun) -> dict[str, Any]:
    """What the plots draw, as arrays (the report and the tests read the same data):
    ``t`` (R,), ``tension`` (R, 3) per-arm peak since the previous record [N],
    ``tension_peak`` (R,) every-step peak [N], and ``capture`` (F, 7) per tethered frame
    [t, tension arm 1..3, peak, strain, penetration]."""
    r = run.records
    cap = np.array(run.capture_series, dtype=float).reshape(-1, 7)
    return {
        "t": np.array(r["t"], dtype=float),
        "tension": np.array(r["tension"], dtype=float).reshape(-1, 3),
        "tension_peak": np.array(r["tension_peak"], dtype=float),
        "capture": cap,
    }


def plots(run: SitlRun, out: Path) -> list[str]:
    """Time series, the capture window, 3D capture snapshots and the capture GIF; the
    file names written. Every tension drawn is a peak since the previous sample (the
    plant's every-step maximum as well), so no spike falls between samples."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = run.records
    t = np.array(r["t"])
    files = []
    series = [
        ("tether_tension.png", "tension", "max segment tension per arm [N]"),
        ("state_of_charge.png", "soc", "battery state of charge"),
        ("delta_v.png", "dv", "Δv used [m/s]"),
        ("drag_device_pressure.png", "pressure", "drag device pressure [Pa]"),
    ]
    styles = ("-", "--", ":")
    for name, key, label in series:
        y = np.array(r[key], dtype=float)
        fig, ax = plt.subplots(figsize=(6.4, 3.4))
        for k in range(y.shape[1]):
            ax.plot(t, y[:, k], styles[k % 3], lw=1.6 - 0.4 * k, label=f"module {k + 1}")
        if key == "tension":
            peak = np.array(r["tension_peak"], dtype=float)
            i = int(np.argmax(peak)) if peak.size else 0
            if peak.size and peak[i] > 0:
                ax.plot(t, peak, "k.", ms=3, label="peak at any step")
                ax.annotate(f"peak {peak[i]:.4g} N at t = {t[i]:.1f} s", (t[i], peak[i]),
                            fontsize=7, xytext=(5, -10), textcoords="offset points")  # fmt: skip
        ax.set_title(f"{label}\n{title(run)}", fontsize=8)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        files.append(name)
    cov = np.array([[np.nan if c is None else c for c in row] for row in r["coverage"]])
    fig, ax = plt.subplots(figsize=(6.4, 3.4))
    for k in range(cov.shape[1]):
        ax.plot(t, cov[:, k], styles[k % 3], label=f"module {k + 1}")
    ax.set_title(f"map coverage (flight telemetry)\n{title(run)}", fontsize=8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("map coverage (from flight telemetry)")
    if np.all(np.isnan(cov)):
        ax.text(0.5, 0.5, "no coverage channel in the flight telemetry", ha="center",
                transform=ax.transAxes)  # fmt: skip
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "map_coverage.png", dpi=110)
    plt.close(fig)
    files.append("map_coverage.png")
    files += _capture_window(run, out, plt)
    files += _capture_figures(run, out, plt)
    return files


def _capture_window(run: SitlRun, out: Path, plt: Any) -> list[str]:
    """The tethered phase alone (a spike on the whole mission's axis): tension per arm
    and at any step, tether strain, contact penetration, per frame."""
    cap = plotted_series(run)["capture"]
    if not len(cap):
        return []
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(6.4, 6.0))
    tc = cap[:, 0]
    for k in range(3):
        axes[0].plot(tc, cap[:, 1 + k], ("-", "--", ":")[k], label=f"module {k + 1}")
    axes[0].plot(tc, cap[:, 4], "k.", ms=3, label="peak at any step")
    axes[0].set_ylabel("tension [N]")
    axes[1].plot(tc, cap[:, 5], "-")
    axes[1].set_ylabel("max strain")
    axes[2].plot(tc, 1e3 * cap[:, 6], "-")
    axes[2].set_ylabel("max penetration [mm]")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[0].set_title(f"capture window (tethered phase, per 20 ms frame)\n{title(run)}",
                      fontsize=8)  # fmt: skip
    fig.tight_layout()
    fig.savefig(out / "capture_window.png", dpi=110)
    plt.close(fig)
    return ["capture_window.png"]


def _box_edges(run: SitlRun, tr: np.ndarray, tq: np.ndarray) -> list[np.ndarray]:
    from scipy.spatial.transform import Rotation

    m = run.plant.model
    v = Rotation.from_quat(tq).apply(m.vertices) + tr
    return [v[list(e)] for e in m.edges]


def _draw(ax: Any, run: SitlRun, x: np.ndarray, pose: np.ndarray, title: str) -> None:
    m = run.plant.model
    for seg in _box_edges(run, pose[:3], pose[3:]):
        ax.plot(*seg.T, color="0.4", lw=0.8)
    for a in range(m.n_modules):
        idx = m.arm_points(a)
        ax.plot(*x[idx].T, lw=1.0)
        ax.scatter(*x[idx[-1]], s=14, color="k")
    ax.set_title(title, fontsize=8)
    c = pose[:3]
    for setter, i in ((ax.set_xlim, 0), (ax.set_ylim, 1), (ax.set_zlim, 2)):
        setter(c[i] - 2.2, c[i] + 2.2)
    ax.set_box_aspect((1, 1, 1))
    ax.tick_params(labelsize=5)
    ax.set_xlabel("x_I [m]", fontsize=6)
    ax.set_ylabel("y_I [m]", fontsize=6)
    ax.set_zlabel("z_I [m]", fontsize=6)


def _capture_figures(run: SitlRun, out: Path, plt: Any) -> list[str]:
    frames = run.capture_frames
    if not frames:
        return []
    n = min(6, len(frames))
    pick = np.linspace(0, len(frames) - 1, n).round().astype(int)
    fig = plt.figure(figsize=(3.0 * n, 3.2))
    for j, i in enumerate(pick):
        t, x, pose, _ = frames[i]
        ax = fig.add_subplot(1, n, j + 1, projection="3d")
        _draw(ax, run, x, pose, f"t = {t:.2f} s")
    fig.tight_layout()
    fig.savefig(out / "capture_snapshots.png", dpi=130)
    plt.close(fig)
    from PIL import Image

    images = []
    gif_pick = np.linspace(0, len(frames) - 1, min(40, len(frames))).round().astype(int)
    for i in dict.fromkeys(gif_pick.tolist()):
        t, x, pose, _ = frames[i]
        fig = plt.figure(figsize=(3.6, 3.6))
        ax = fig.add_subplot(projection="3d")
        _draw(ax, run, x, pose, f"capture  t = {t:.2f} s")
        fig.canvas.draw()
        images.append(Image.fromarray(np.asarray(fig.canvas.buffer_rgba())).convert("P"))
        plt.close(fig)
    images[0].save(out / "capture.gif", save_all=True, append_images=images[1:], duration=80,
                   loop=0)  # fmt: skip
    return ["capture_snapshots.png", "capture.gif"]
