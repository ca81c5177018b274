"""The definition of ``captured`` (used by ``bolas sim run`` and documented there).

A run **captured** the target iff both hold:

1. *wrap*: at the end of the horizon, tether nodes lie within ``wrap_margin_m``
   (default 5 cm) of at least ``wrap_faces`` (default 3) distinct faces of the target —
   a node is "on" the face it is furthest outside of (inside: the face of least depth),
   so ≥ 3 faces means the tether bends around at least two edges of the target;
2. *hold*: from the first sample at which the wrap condition held until the end of the
   horizon, every module's centre stays within ``hold_distance_m`` of the target's centre
   (default: arm length + module size + the target's circumradius — the farthest a
   module can be while its arm still touches the target).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation


def faces_near(model: Any, x_nodes: np.ndarray, tr: np.ndarray, tq: np.ndarray) -> set[int]:
    """Target faces with a tether node within the wrap margin, at one sample."""
    p_T = Rotation.from_quat(tq).inv().apply(x_nodes - tr)
    s = p_T @ model.normals.T - model.offsets[None, :]  # (N, F) face-plane distances
    face = np.argmax(s, axis=1)
    sd = s[np.arange(len(face)), face]
    # outside near an edge the plane distance underestimates the distance: also require
    # the distance to the bounding box of the target to be within the margin (exact for boxes)
    lo, hi = model.vertices.min(axis=0), model.vertices.max(axis=0)
    gap = np.linalg.norm(np.maximum(np.maximum(lo - p_T, p_T - hi), 0.0), axis=1)
    near = (sd <= model.report.capture["wrap_margin_m"]) & (
        gap <= model.report.capture["wrap_margin_m"]
    )
    return set(int(f) for f in face[near])


def evaluate(model: Any, res: Any) -> dict[str, Any]:
    """Capture verdict and its evidence from the run's samples."""
    N = model.n_nodes
    need = int(model.report.capture["wrap_faces"])
    hold = float(model.report.capture["hold_distance_m"])
    wrapped = [
        len(faces_near(model, res.x[s, :N], res.tr[s], res.tq[s])) for s in range(len(res.t))
    ]
    first = next((s for s, n in enumerate(wrapped) if n >= need), None)
    dist = np.linalg.norm(res.x[:, N:] - res.tr[:, None, :], axis=2)  # (S, M)
    wrap_end = wrapped[-1] >= need
    held = first is not None and bool(np.all(dist[first:] <= hold))
    return {
        "captured": bool(wrap_end and held),
        "faces_wrapped_final": wrapped[-1],
        "faces_wrapped_max": max(wrapped),
        "wrap_first_s": None if first is None else float(res.t[first]),
        "max_module_distance_after_wrap_m": None if first is None else float(dist[first:].max()),
        "hold_distance_m": hold,
        "wrap_margin_m": float(model.report.capture["wrap_margin_m"]),
        "wrap_faces_needed": need,
        "definition": (
            f"tether nodes within {model.report.capture['wrap_margin_m']:g} m of >= {need} target "
            f"faces at the horizon, and every module within {hold:.3g} m of the target "
            "centre from the first wrap to the horizon"
        ),
    }
