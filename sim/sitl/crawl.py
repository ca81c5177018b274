"""Crawling: a latched module walks over the convex target on its micro-spine gripper.

A module on the surface is a *stance*: the face it grips (index into the target's face
planes ``n_f · x + d_f ≤ 0``, ``T`` frame), the grip point ``s`` on that face and a unit
heading ``h`` in the face's plane. A step (``CrawlParams``, assumed gait: the spine pads
lifted and set down in turn, hold kept) first turns the heading about the face normal by
``turn_rad``, then moves the grip point ``length_m`` along it on the surface: straight on
the face, and across an edge onto the next face by unfolding — the heading is rotated
about the edge by the dihedral angle (the rotation taking the old face's normal to the
new one's), the shortest path over the edge. On a convex polyhedron this always stays on
the surface; a path through a vertex leaves by one of the faces there.

Body pose of a stance *(assumed mount)*: the module stands ``standoff_m`` above the grip
point along the face normal ``n`` (half the 1U edge: its gripper face on the surface) and
pitched so that its camera axis ``+z_B`` looks along the heading, ``tilt_deg`` below the
face plane: ``z_B = cos τ h − sin τ n``, ``x_B = n × h``, ``y_B = z_B × x_B`` (so
``n = cos τ y_B − sin τ z_B`` in ``B``, which the flight software's planner uses).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from sim.devices.models.raycast import halfspaces

#: a grip point is on a face when it is within this of its plane and inside the others, m
_ON_FACE_TOL_M = 1e-12


class CrawlParams(BaseModel):
    """The gait *(assumed: a micro-spine gripper's release–swing–engage cycle)*."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    step_s: float = Field(default=4.0, gt=0.0, description="one step, pads moved in turn")
    max_step_m: float = Field(default=0.15, gt=0.0, description="longest step")
    grip_energy_j: float = Field(default=2.0, ge=0.0, description="energy of one step")
    standoff_m: float = Field(default=0.05, ge=0.0, description="body centre above the face")
    tilt_deg: float = Field(default=20.0, ge=0.0, lt=90.0, description="camera below the face")


@dataclass(frozen=True, slots=True)
class Stance:
    """Face index, grip point ``s_T`` (3,) on it, unit heading ``h_T`` (3,) in its plane."""

    face: int
    s_T: np.ndarray
    h_T: np.ndarray


class SurfaceWalker:
    """Stances and steps on the convex hull of ``vertices_T`` (V, 3) (module docstring)."""

    def __init__(self, vertices_T: np.ndarray, params: CrawlParams | None = None) -> None:
        planes = halfspaces(np.asarray(vertices_T, dtype=float))
        self.normals = planes[:, :3]
        self.offsets = planes[:, 3]
        self.p = params or CrawlParams()

    # ---------------------------------------------------------------- stances
    def nearest_stance(self, p_T: np.ndarray, look_T: np.ndarray) -> Stance:
        """The stance under a body at ``p_T`` whose camera looks along ``look_T``: the face
        whose plane ``p_T`` is farthest outside, the point on that face nearest ``p_T``,
        the heading ``look_T`` projected into the face (any tangent if it is normal)."""
        face = int(np.argmax(self.normals @ p_T + self.offsets))
        n = self.normals[face]
        s = self._clamp_to_face(face, p_T - (n @ p_T + self.offsets[face]) * n)
        return Stance(face, s, self._tangent(n, np.asarray(look_T, dtype=float)))

    def _tangent(self, n: np.ndarray, v: np.ndarray) -> np.ndarray:
        t = v - (v @ n) * n
        norm = float(np.linalg.norm(t))
        if norm < 1e-9:  # along the normal: any tangent will do
            t = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
            norm = float(np.linalg.norm(t))
        return t / norm

    def _clamp_to_face(self, face: int, s: np.ndarray) -> np.ndarray:
        """``s`` (on the face's plane) pulled onto the face: towards the face's centroid
        until inside every other plane (exact for a point already on it)."""
        inside = self.normals @ s + self.offsets
        inside[face] = 0.0
        if np.all(inside <= _ON_FACE_TOL_M):
            return s
        c = self.face_centroid(face)
        lo, hi = 0.0, 1.0  # s + t (c − s): t = 1 is inside
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            q = s + mid * (c - s)
            g = self.normals @ q + self.offsets
            g[face] = 0.0
            lo, hi = (lo, mid) if np.all(g <= _ON_FACE_TOL_M) else (mid, hi)
        return s + hi * (c - s)

    def face_centroid(self, face: int) -> np.ndarray:
        """Mean of the hull vertices on the face (a point inside it), ``T``, m."""
        verts = self._vertices_on(face)
        return verts.mean(axis=0)

    def _vertices_on(self, face: int) -> np.ndarray:
        """Corners of the face: the intersections of its plane with two others that lie
        inside every plane."""
        out = []
        n, d = self.normals, self.offsets
        F = len(n)
        for i in range(F):
            for j in range(i + 1, F):
                if face in (i, j):
                    continue
                A = np.array([n[face], n[i], n[j]])
                if abs(np.linalg.det(A)) < 1e-12:
                    continue
                x = np.linalg.solve(A, -np.array([d[face], d[i], d[j]]))
                if np.all(n @ x + d <= 1e-9):
                    out.append(x)
        return np.unique(np.round(np.array(out), 12), axis=0)

    # ---------------------------------------------------------------- steps
    def step(self, st: Stance, turn_rad: float, length_m: float) -> tuple[Stance, int]:
        """The stance after turning ``turn_rad`` about the face normal (right-handed) and
        walking ``length_m`` (clipped to ``max_step_m``); and the edges crossed."""
        n = self.normals[st.face]
        h = _rotate(st.h_T, n, float(turn_rad))
        left = min(max(float(length_m), 0.0), self.p.max_step_m)
        face, s, crossed = st.face, st.s_T.copy(), 0
        for _ in range(4 * len(self.normals)):  # each pass crosses at most one edge
            n = self.normals[face]
            t_exit, nxt = self._exit(face, s, h)
            if t_exit >= left:
                end = s + left * h
                end -= (n @ end + self.offsets[face]) * n  # no drift off the plane
                return Stance(face, end, h), crossed
            s = s + t_exit * h
            left -= t_exit
            h = self._unfold(h, n, self.normals[nxt])
            face, crossed = nxt, crossed + 1
        return Stance(face, s, h), crossed

    def _exit(self, face: int, s: np.ndarray, h: np.ndarray) -> tuple[float, int]:
        """Distance along ``h`` to where the path leaves the face, and the face it enters."""
        rate = self.normals @ h
        gap = -(self.normals @ s + self.offsets)  # >= 0 inside
        best, nxt = math.inf, face
        for g in range(len(self.normals)):
            if g == face or rate[g] <= 1e-12:
                continue
            t = max(gap[g], 0.0) / rate[g]
            if t < best:
                best, nxt = t, g
        return best, nxt

    @staticmethod
    def _unfold(h: np.ndarray, n_from: np.ndarray, n_to: np.ndarray) -> np.ndarray:
        """``h`` rotated by the rotation about the common edge taking ``n_from`` to
        ``n_to`` (a geodesic continues straight in the unfolded faces)."""
        axis = np.cross(n_from, n_to)
        s = float(np.linalg.norm(axis))
        if s < 1e-12:
            return h
        angle = math.atan2(s, float(n_from @ n_to))
        out = _rotate(h, axis / s, angle)
        out = out - (out @ n_to) * n_to
        return out / np.linalg.norm(out)

    # ---------------------------------------------------------------- body pose
    def body_pose(self, st: Stance) -> tuple[np.ndarray, np.ndarray]:
        """Module centre ``p_T`` (3,) and ``R_TB`` (3, 3) of a stance (module docstring)."""
        n, h = self.normals[st.face], st.h_T
        tau = math.radians(self.p.tilt_deg)
        z = math.cos(tau) * h - math.sin(tau) * n
        x = np.cross(n, h)
        y = np.cross(z, x)
        return st.s_T + self.p.standoff_m * n, np.column_stack([x, y, z])


def _rotate(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """``v`` rotated by ``angle`` (rad, right-handed) about unit ``axis`` (Rodrigues)."""
    c, s = math.cos(angle), math.sin(angle)
    return v * c + np.cross(axis, v) * s + axis * (axis @ v) * (1.0 - c)


class Crawler:
    """The crawl steps of the latched modules on a ``RigidAssembly`` (``rigid``).

    ``start(k, t_s, turn_rad, length_m)`` begins a step of module ``k`` (refused while one
    is under way); ``advance(t_s)`` re-seats every module whose step has ended
    (``RigidAssembly.move_module``: the module's pose jumps to the new stance at the end of
    the step; the pads hold it meanwhile). A module's first stance is the one
    under its latched pose (``SurfaceWalker.nearest_stance``). Counted per module: steps,
    edges crossed, surface distance walked (m), grip energy (J).
    """

    def __init__(self, walker: SurfaceWalker, rigid: Any) -> None:
        self.walker = walker
        self.rigid = rigid
        M = len(rigid.modules)
        self.stances: list[Stance | None] = [None] * M
        self.pending: dict[int, tuple[float, Stance, int, float]] = {}
        self.steps = [0] * M
        self.edges = [0] * M
        self.distance_m = [0.0] * M
        self.energy_j = [0.0] * M

    def stance(self, k: int) -> Stance:
        """Module ``k``'s stance now (the one under its latched pose before any step)."""
        st = self.stances[k]
        if st is None:
            st = self.walker.nearest_stance(self.rigid.modules[k].p_T, self.rigid.R_TB[k][:, 2])
            self.stances[k] = st
        return st

    def stepping(self, k: int) -> bool:
        return k in self.pending

    def start(self, k: int, t_s: float, turn_rad: float, length_m: float) -> bool:
        """Begin a step; False if module ``k`` is already stepping or the input is not
        finite."""
        if k in self.pending or not (math.isfinite(turn_rad) and math.isfinite(length_m)):
            return False
        new, crossed = self.walker.step(self.stance(k), turn_rad, length_m)
        walked = min(max(length_m, 0.0), self.walker.p.max_step_m)
        self.pending[k] = (t_s + self.walker.p.step_s, new, crossed, walked)
        self.energy_j[k] += self.walker.p.grip_energy_j
        return True

    def power_w(self, k: int) -> float:
        """Electrical power of module ``k``'s gripper now, W (the step's energy spread
        over its duration)."""
        return self.walker.p.grip_energy_j / self.walker.p.step_s if k in self.pending else 0.0

    def advance(self, t_s: float) -> list[int]:
        """Re-seat the modules whose step has ended by ``t_s``; returns them."""
        done = [k for k, (t_end, *_) in self.pending.items() if t_s >= t_end - 1e-9]
        for k in done:
            _, new, crossed, walked = self.pending.pop(k)
            p_T, R_TB = self.walker.body_pose(new)
            self.rigid.move_module(k, p_T, R_TB)
            self.stances[k] = new
            self.steps[k] += 1
            self.edges[k] += crossed
            self.distance_m[k] += walked
        return done

    def summary(self) -> dict[str, Any]:
        return {
            "steps": list(self.steps),
            "edges_crossed": list(self.edges),
            "distance_m": [round(d, 3) for d in self.distance_m],
            "grip_energy_j": [round(e, 3) for e in self.energy_j],
            "params": self.walker.p.model_dump(),
        }
