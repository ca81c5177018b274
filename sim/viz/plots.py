"""Plots of a plant run (matplotlib, Agg backend): 3D snapshots, tension and energy, GIF.

All functions take a ``sim.physics.run.RunResult`` and write files; they return the paths.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _target_edges_I(model: Any, tr: np.ndarray, tq: np.ndarray) -> list[np.ndarray]:
    from scipy.spatial.transform import Rotation

    if model.target_kind == 0:
        return []
    R = Rotation.from_quat(tq)
    verts = R.apply(model.vertices) + tr
    return [np.vstack([verts[a], verts[b]]) for a, b in model.edges]


def _draw(ax: Any, model: Any, res: Any, s: int, lim: float, center: np.ndarray) -> None:
    x = res.x[s]
    for arm in range(model.arms):
        pts = x[model.arm_points(arm)]
        ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "-", lw=1.0, color=f"C{arm}")
        ax.scatter(*pts[-1], s=30, color=f"C{arm}", marker="s")
    for seg in _target_edges_I(model, res.tr[s], res.tq[s]):
        ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], "k-", lw=0.8)
    ax.set_xlim(center[0] - lim, center[0] + lim)
    ax.set_ylim(center[1] - lim, center[1] + lim)
    ax.set_zlim(center[2] - lim, center[2] + lim)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(f"t = {res.t[s]:.3f} s", fontsize=9)


def _frame(res: Any) -> tuple[float, np.ndarray]:
    """Half-width and centre of a view that follows the target (or the hub)."""
    model = res.model
    lim = 0.6 * (model.nodes_per_arm + 1) * float(model.l0[1]) + 1.0
    center = res.tr[0] if model.target_kind != 0 else res.x[0, 0]
    return lim, np.asarray(center)


def snapshots(res: Any, out: Path, count: int = 6) -> list[Path]:
    """``count`` 3D snapshots at evenly spaced sample times, one PNG each."""
    plt = _plt()
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    lim, center = _frame(res)
    for s in np.linspace(0, len(res.t) - 1, count).astype(int):
        fig = plt.figure(figsize=(5, 5))
        ax = fig.add_subplot(projection="3d")
        c = res.tr[s] if res.model.target_kind != 0 else res.x[s, 0]
        _draw(ax, res.model, res, int(s), lim, np.asarray(c) if res.model.target_kind else center)
        path = out / f"snapshot_{int(s):04d}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        paths.append(path)
    return paths


def tension_energy(res: Any, out: Path) -> list[Path]:
    """Max tether tension vs time and the energy terms vs time (two PNGs)."""
    from sim.physics.run import ENERGY_NAMES

    plt = _plt()
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(res.t, res.tension_max)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("max segment tension (N)")
    ax.set_title(res.model.name)
    fig.tight_layout()
    p1 = out / "tension.png"
    fig.savefig(p1, dpi=100)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for j, name in enumerate(ENERGY_NAMES):
        if np.any(res.energy[:, j]):
            ax.plot(res.t, res.energy[:, j], label=name)
    ax.plot(res.t, res.energy.sum(axis=1), "k--", label="total")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("energy (J)")
    ax.legend(fontsize=7)
    ax.set_title(res.model.name)
    fig.tight_layout()
    p2 = out / "energy.png"
    fig.savefig(p2, dpi=100)
    plt.close(fig)
    return [p1, p2]


def animation(res: Any, out: Path, frames: int = 60) -> Path:
    """GIF of the run (pillow writer), ``frames`` evenly spaced samples."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    plt = _plt()
    out.mkdir(parents=True, exist_ok=True)
    fig = plt.figure(figsize=(4.5, 4.5))
    ax = fig.add_subplot(projection="3d")
    lim, center = _frame(res)
    idx = np.linspace(0, len(res.t) - 1, min(frames, len(res.t))).astype(int)

    def draw(k: int) -> None:
        ax.cla()
        s = int(idx[k])
        c = res.tr[s] if res.model.target_kind != 0 else center
        _draw(ax, res.model, res, s, lim, np.asarray(c))

    anim = FuncAnimation(fig, draw, frames=len(idx))
    path = out / "capture.gif"
    anim.save(path, writer=PillowWriter(fps=12))
    plt.close(fig)
    return path


def work_precision(rows: list[dict[str, Any]], out: Path, title: str) -> Path:
    """Error vs wall time, one line per integrator (log–log)."""
    plt = _plt()
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6, 4))
    for scene in sorted({r["scene"] for r in rows}):
        for method in sorted({r["integrator"] for r in rows if r["scene"] == scene}):
            pts = [
                r
                for r in rows
                if r["scene"] == scene and r["integrator"] == method and r.get("error_m")
            ]
            if pts:
                ax.loglog(
                    [r["wall_s"] for r in pts],
                    [r["error_m"] for r in pts],
                    "o-",
                    label=f"{scene} {method}",
                )
    ax.axhline(1e-3, color="grey", ls=":", lw=0.8)
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel("module position error at horizon (m)")
    ax.set_title(title)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = out / "work_precision.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
