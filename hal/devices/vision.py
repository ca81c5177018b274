"""FPGA 3D-vision board: relative pose of the target, depth frames, point clouds.

Camera frame ``C``: origin at the optical centre, +z along the boresight, +x to the
right of the image, +y down (pinhole convention). Pixel ``(row, col)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from hal.devices.base import Device, Reading

_NAN3 = np.full(3, np.nan)


@dataclass(frozen=True, slots=True, kw_only=True)
class PoseReading(Reading):
    """Target pose relative to the camera.

    ``r_C_m`` (3,): target centre in ``C``, metres. ``q_CT`` (4,): rotates target-frame
    vectors into ``C``, scalar last (x, y, z, w). ``quality``: 0..1 (board's fit score).
    ``target_seen``: False when the board has no lock (then ``valid`` is False too).
    """

    r_C_m: np.ndarray = field(default_factory=lambda: _NAN3.copy())
    q_CT: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))
    quality: float = float("nan")
    target_seen: bool = False


@dataclass(frozen=True, slots=True, kw_only=True)
class DepthFrame(Reading):
    """A depth image: ``depth_m`` (height, width) z-depth in metres, NaN where no return.

    ``frame_id``: the board's frame counter. ``fx_px, fy_px, cx_px, cy_px``: pinhole
    intrinsics in pixels, so pixel (row, col) at depth z is the point
    ``((col - cx)/fx * z, (row - cy)/fy * z, z)`` in ``C``.
    """

    depth_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    frame_id: int = -1
    fx_px: float = float("nan")
    fy_px: float = float("nan")
    cx_px: float = float("nan")
    cy_px: float = float("nan")


@dataclass(frozen=True, slots=True, kw_only=True)
class PointCloud(Reading):
    """Points ``points_C_m`` (N, 3) in the camera frame, metres; ``frame_id`` as above."""

    points_C_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    frame_id: int = -1


class VisionBoard(Device, Protocol):
    """The vision board."""

    def read_pose(self) -> PoseReading:
        """Latest relative pose of the target."""
        ...

    def read_depth_frame(self) -> DepthFrame:
        """Capture and transfer one depth frame (multi-frame transfer)."""
        ...

    def read_point_cloud(self) -> PointCloud:
        """Capture and transfer one point cloud (multi-frame transfer)."""
        ...
