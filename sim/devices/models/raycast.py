"""Depth images by casting pinhole-camera rays at a convex polyhedron (numpy).

The polyhedron is its convex hull (``scipy.spatial.ConvexHull``): half-spaces
n_k · x + d_k ≤ 0. A ray x = t u (camera at the origin) enters at
t_in = max_{n·u<0} (−d/(n·u)) and leaves at t_out = min_{n·u>0} (−d/(n·u)); it hits when
t_in ≤ t_out and t_in > 0 (and no face parallel to the ray has the origin outside it).
With u = ((col − cx)/fx, (row − cy)/fy, 1), t_in is the z-depth directly.
"""

from __future__ import annotations

import functools

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.spatial import ConvexHull


class CameraParams(BaseModel):
    """Pinhole depth camera *(assumed: 64 × 48 px, 60° horizontal field, 20 m range)*."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    width_px: int = Field(default=64, ge=1, le=1024)
    height_px: int = Field(default=48, ge=1, le=1024)
    hfov_deg: float = Field(default=60.0, gt=0.0, lt=179.0)
    max_range_m: float = Field(default=20.0, gt=0.0)

    @property
    def fx_px(self) -> float:
        """Focal length, pixels (square pixels: fy = fx)."""
        return self.width_px / 2.0 / np.tan(np.radians(self.hfov_deg) / 2.0)

    @property
    def cx_px(self) -> float:
        """Principal point column."""
        return (self.width_px - 1) / 2.0

    @property
    def cy_px(self) -> float:
        """Principal point row."""
        return (self.height_px - 1) / 2.0

    def ray_directions(self) -> np.ndarray:
        """(h·w, 3) ray directions with z = 1, row-major over pixels (a new array)."""
        return _ray_directions(self).copy()


@functools.lru_cache(maxsize=16)
def _ray_directions(camera: CameraParams) -> np.ndarray:
    """``camera.ray_directions()``, computed once per camera (read-only)."""
    rows, cols = np.mgrid[0 : camera.height_px, 0 : camera.width_px]
    x = (cols.ravel() - camera.cx_px) / camera.fx_px
    y = (rows.ravel() - camera.cy_px) / camera.fx_px
    dirs = np.column_stack([x, y, np.ones_like(x)])
    dirs.flags.writeable = False
    return dirs


def halfspaces(vertices: np.ndarray) -> np.ndarray:
    """(F, 4) outward half-spaces [n, d] (n unit, n·x + d ≤ 0 inside) of the hull."""
    eq = ConvexHull(np.asarray(vertices, dtype=float)).equations
    # qhull gives one plane per triangle: coplanar facets repeat a plane (a cube: 12 → 6)
    return np.unique(np.round(eq, 12), axis=0)


def raycast(planes: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """Hit parameter t (R,) of rays ``dirs`` (R, 3) from the origin; inf where missed."""
    n, d = planes[:, :3], planes[:, 3]
    denom = dirs @ n.T  # (R, F)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -d[None, :] / denom
    t_in = np.where(denom < 0, t, -np.inf).max(axis=1)
    t_out = np.where(denom > 0, t, np.inf).min(axis=1)
    outside = d > 0  # faces the origin is outside of: a ray parallel to one misses
    parallel_out = (np.abs(denom[:, outside]) < 1e-15).any(axis=1)
    hit = (t_in <= t_out) & (t_in > 0) & ~parallel_out
    return np.where(hit, t_in, np.inf)


def depth_image(
    camera: CameraParams,
    vertices_C_m: np.ndarray,
    noise_std_m: float = 0.0,
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """(h, w) z-depth of the polyhedron, metres; NaN where no return (miss, beyond range)."""
    t = raycast(halfspaces(vertices_C_m), _ray_directions(camera))
    if noise_std_m > 0.0:
        rng = rng or np.random.default_rng()
        t = t + rng.normal(0.0, noise_std_m, t.shape)
    t = np.where((t > 0) & (t <= camera.max_range_m), t, np.nan)
    return t.reshape(camera.height_px, camera.width_px)


def depth_to_points(camera: CameraParams, depth_m: np.ndarray) -> np.ndarray:
    """(N, 3) camera-frame points of the valid pixels of ``depth_m``."""
    z = depth_m.ravel()
    ok = np.isfinite(z)
    return _ray_directions(camera)[ok] * z[ok, None]
