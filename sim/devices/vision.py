"""Vision board emulator (serial COBS): pose with noise, depth frames ray-cast from the
target polyhedron (``models.raycast``) with noise, point clouds, chunked transfers.

Pose lock *(assumed behaviour of a model-based tracker: the board registers its depth
image to the known target model)*. The board has a pose when either

- the target's centre is in the field of view (the whole-object tracker at range), or
- the visible part of the model pins all six degrees of freedom: the target covers at
  least ``pose_min_fraction`` of the image and at least ``pose_min_vertices`` of its
  vertices are visible (in the field of view, within range, on a face turned toward the
  camera). A flat patch of one face alone leaves the in-plane translation and the
  rotation about its normal free; a visible corner fixes them by its edges.

Close up (a module latched on a face sees part of it) the second rule holds where the
first does not. The pose noise grows as the visible part shrinks: its standard
deviations are scaled by ``sqrt(pose_ref_fraction / fraction)`` when the target covers
less than ``pose_ref_fraction`` of the image (fewer pixels in the registration)."""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from drivers.errors import ProtocolError
from drivers.protocols import vision as vp
from drivers.transfer import make_transfer
from sim.devices.base import Emulator
from sim.devices.models.raycast import (
    CameraParams,
    depth_image,
    depth_to_points,
    halfspaces,
    raycast,
)
from sim.devices.plant import Plant


class VisionParams(BaseModel):
    """Camera and noise *(assumed)*."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    camera: CameraParams = CameraParams()
    depth_noise_m: float = Field(default=0.002, ge=0.0)
    position_noise_m: float = Field(default=0.005, ge=0.0)
    attitude_noise_rad: float = Field(default=0.002, ge=0.0)
    pose_min_fraction: float = Field(default=0.05, ge=0.0, le=1.0)
    pose_min_vertices: int = Field(default=1, ge=1)
    pose_ref_fraction: float = Field(default=0.25, gt=0.0, le=1.0)
    seed: int = 0


class VisionEmulator(Emulator):
    """Answers GET_POSE / GET_FRAME / GET_CHUNKS."""

    def __init__(self, plant: Plant, params: VisionParams | None = None) -> None:
        super().__init__(plant)
        self.p = params or VisionParams()
        self.rng = np.random.default_rng(self.p.seed)
        self.frame_id = 0
        self.transfer_id = 0
        self._last: dict[int, list[bytes]] = {}
        self._fx_px = self.p.camera.fx_px  # (a computed property: once, not per pose)
        self._sigma = np.repeat([self.p.position_noise_m, self.p.attitude_noise_rad], 3)

    def _in_view(self, p: np.ndarray) -> np.ndarray:
        """Which camera-frame points (N, 3) are in front and inside the image."""
        cam, fx = self.p.camera, self._fx_px
        z = p[:, 2]
        zs = np.where(z > 0, z, 1.0)
        return (
            (z > 0)
            & (np.abs(p[:, 0] / zs) * fx <= cam.width_px / 2)
            & (np.abs(p[:, 1] / zs) * fx <= cam.height_px / 2)
        )

    def visible_part(self) -> tuple[float, int]:
        """(fraction of the image on the target, visible vertices) from the true geometry."""
        cam = self.p.camera
        v = self.plant.target_vertices_C_m()
        planes = halfspaces(v)
        t = raycast(planes, cam.ray_directions())
        fraction = float(np.mean(t <= cam.max_range_m))
        front = planes[planes[:, 3] > 0.0]  # faces the camera is outside of: turned to it
        on_front = np.abs(v @ front[:, :3].T + front[:, 3]) < 1e-9 * (1.0 + np.abs(v).max())
        visible = on_front.any(axis=1) & self._in_view(v)
        visible &= np.linalg.norm(v, axis=1) <= cam.max_range_m
        return fraction, int(visible.sum())

    def lock(self) -> tuple[bool, float]:
        """(the board has a pose, noise scale) by the rules of the module docstring."""
        r, _ = self.plant.target_pose_C()
        if bool(self._in_view(np.asarray(r, dtype=float)[None, :])[0]):
            return True, 1.0
        fraction, vertices = self.visible_part()
        p = self.p
        if fraction >= p.pose_min_fraction and fraction > 0.0 and vertices >= p.pose_min_vertices:
            return True, math.sqrt(max(1.0, p.pose_ref_fraction / fraction))
        return False, 1.0

    def pose(self) -> vp.PoseMsg:
        """Noisy pose, or no lock (see the module docstring)."""
        r, q = self.plant.target_pose_C()
        seen, scale = self.lock()
        f = self.telemetry_filter({"r_C_m": r, "q_CT": q})
        p = self.p
        if p.attitude_noise_rad > 0.0:
            # one draw of 6 (position, then attitude): the numbers two draws of 3 give
            noise = (self.rng.standard_normal(6) * self._sigma * scale).tolist()
        else:
            noise = (self.rng.normal(0.0, p.position_noise_m, 3) * scale).tolist()
        rx, ry, rz = np.asarray(f["r_C_m"], dtype=float).tolist()
        r_out = (rx + noise[0], ry + noise[1], rz + noise[2])
        q_out = tuple(np.asarray(f["q_CT"], dtype=float).tolist())
        if p.attitude_noise_rad > 0.0:
            q_out = _quat_mul_f(_small_rotation_f(noise[3], noise[4], noise[5]), q_out)
        quality = 0.95 / scale if seen else 0.0
        return vp.PoseMsg(bool(seen), r_out, q_out, quality)

    def _frame(self, kind: int) -> list[tuple[int, bytes]]:
        cam = self.p.camera
        depth = depth_image(cam, self.plant.target_vertices_C_m(), self.p.depth_noise_m, self.rng)
        depth = np.asarray(self.telemetry_filter({"depth_m": depth})["depth_m"])
        self.frame_id += 1
        self.transfer_id = (self.transfer_id + 1) & 0xFFFF
        if kind == vp.FRAME_DEPTH:
            blob = vp.depth_to_blob(depth)
        else:
            blob = vp.points_to_blob(depth_to_points(cam, depth))
        header, chunks = make_transfer(self.transfer_id, blob, vp.CHUNK_SIZE)
        self._last = {self.transfer_id: chunks}
        start = vp.StartMsg(header, kind, cam.width_px, cam.height_px, self.frame_id,
                            (cam.fx_px, cam.fx_px, cam.cx_px, cam.cy_px))  # fmt: skip
        out = [(vp.XFER_START, vp.encode_start(start))]
        out += [(vp.CHUNK, vp.encode_chunk(self.transfer_id, i, c)) for i, c in enumerate(chunks)]
        return out

    def handle(self, kind: int, body: bytes) -> list[tuple[int, bytes]]:
        """One request."""
        try:
            if kind == vp.GET_POSE:
                return [(vp.POSE, vp.encode_pose(self.pose()))]
            if kind == vp.GET_FRAME:
                if len(body) != 1 or body[0] not in (vp.FRAME_DEPTH, vp.FRAME_POINTS):
                    return [(vp.NACK, bytes([kind, vp.NACK_BAD_ARGS]))]
                return self._frame(body[0])
            if kind == vp.GET_CHUNKS:
                tid, indexes = vp.decode_get_chunks(body)
                chunks = self._last.get(tid)
                if chunks is None or any(i >= len(chunks) for i in indexes):
                    return [(vp.NACK, bytes([kind, vp.NACK_NO_TRANSFER]))]
                return [(vp.CHUNK, vp.encode_chunk(tid, i, chunks[i])) for i in indexes]
        except ProtocolError:
            return [(vp.NACK, bytes([kind, vp.NACK_BAD_ARGS]))]
        return [(vp.NACK, bytes([kind, vp.NACK_UNKNOWN]))]


def _small_rotation(rotvec: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of rotation vector ``rotvec`` (exact, any angle)."""
    angle = float(np.linalg.norm(rotvec))
    if angle < 1e-12:
        return np.array([0.0, 0.0, 0.0, 1.0])
    axis = rotvec / angle
    return np.append(axis * np.sin(angle / 2.0), np.cos(angle / 2.0))


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a ⊗ b, scalar last (same convention as scipy's Rotation)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ])  # fmt: skip


def _small_rotation_f(x: float, y: float, z: float) -> tuple[float, float, float, float]:
    """``_small_rotation`` on plain floats (per pose: no small numpy arrays)."""
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-12:
        return (0.0, 0.0, 0.0, 1.0)
    k = math.sin(angle / 2.0) / angle
    return (x * k, y * k, z * k, math.cos(angle / 2.0))


def _quat_mul_f(
    a: tuple[float, float, float, float], b: tuple[float, ...]
) -> tuple[float, float, float, float]:
    """``_quat_mul`` on plain floats: Hamilton product a ⊗ b, scalar last."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )
