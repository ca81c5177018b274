"""Vision and mapping: target pose for the other apps, surface map of the target.

Pose: the vision board's relative pose of the target is read every ``POSE_PERIOD_S``
during APPROACH and CAPTURE, every ``POSE_PERIOD_SLOW_S`` in SEPARATION and every
``POSE_PERIOD_LATCHED_S`` in LATCHED and MAPPING (the module moves with the target then;
a depth frame takes a fresh pose when the last is older than ``POSE_MAX_AGE_S``),
published on the bus topic ``vision.pose`` (``hal.devices.PoseReading``) and as range
telemetry. Once latched the module moves with the target, so its relative pose is fixed:
with ``LATCHED_POSE_FIXED`` the last valid pose read in LATCHED or MAPPING stands for
every later depth frame when a fresh pose cannot be had (the board loses its lock on a
close view now and then, or never has one from where the module latched yet saw it
once).

Map: in MAPPING a depth frame is taken every ``DEPTH_PERIOD_S``, and at once when the
crawl app asks for one after a step (``request_frame``: fresh pose required). Each finite pixel
``(row, col)`` at depth ``z`` is the camera-frame point
``p_C = ((col − cx)/fx z, (row − cy)/fy z, z)`` (``hal.devices.vision``), taken into the
target frame with the pose of the same moment, ``p_T = R(q_CT)ᵀ (p_C − r_C)``, and fused
into a sparse voxel map of edge ``VOXEL_M`` (``fsw.apps.surface_map``): no shape of the
target is assumed; the map's surface points are the voxel means. Coverage is the
fraction of equal-solid-angle direction bins (``MAP_BANDS`` × ``MAP_SECTORS`` around the
origin of ``T``) holding a surface point.

Downlink in parts: one band of direction bins per part, as PUS TM[3,25] with structure
id :data:`MAP_SID` and samples (band index u8, the band's bins packed as bits, coverage
f64); one part every ``DOWNLINK_PERIOD_S`` in MAPPING (round robin), all bands on
``DOWNLINK_MAP``.
"""

from __future__ import annotations

import math

import numpy as np

from fsw.apps import quat
from fsw.apps.surface_map import SurfaceMap
from fsw.apps.topics import POSE_TOPIC
from fsw.core.commands import NoArgs, command
from fsw.core.component import Component
from fsw.core.events import EventSpec, Severity
from fsw.core.executive import FlightCore
from fsw.core.modes import Mode
from fsw.core.parameters import ParameterSpec
from fsw.core.telemetry import TelemetrySpec, TlmType
from hal.devices.vision import DepthFrame, PoseReading, VisionBoard
from hal.map_file import MapFile, encode_map_file
from hal.packet_link import PacketLink

MAP_SID = 0xC1
_FAST = (Mode.APPROACH, Mode.CAPTURE)
_SLOW = (Mode.SEPARATION,)
_LATCHED = (Mode.LATCHED, Mode.MAPPING)


def depth_points_C(frame: DepthFrame) -> np.ndarray:
    """Camera-frame points (N, 3) of the finite pixels of ``frame``, metres."""
    depth = frame.depth_m
    rows, cols = np.nonzero(np.isfinite(depth) & (depth > 0.0))
    z = depth[rows, cols]
    x = (cols - frame.cx_px) / frame.fx_px * z
    y = (rows - frame.cy_px) / frame.fy_px * z
    return np.column_stack((x, y, z))


class Mapping(Component):
    """Vision board user: pose for the swarm, surface map of the target."""

    NAME = "mapping"
    ID = 0x24
    DESCRIPTION = "target pose, voxel surface map (no prior shape), map downlink in parts"

    POSE_PERIOD_S = ParameterSpec(1, 0.2, ge=0.0, le=60.0, units="s")
    POSE_PERIOD_SLOW_S = ParameterSpec(2, 1.0, ge=0.0, le=600.0, units="s")
    DEPTH_PERIOD_S = ParameterSpec(3, 10.0, ge=0.0, le=3600.0, units="s")
    DOWNLINK_PERIOD_S = ParameterSpec(7, 10.0, ge=0.0, le=3600.0, units="s")
    POSE_MAX_AGE_S = ParameterSpec(8, 1.0, ge=0.0, le=60.0, units="s")
    POSE_PERIOD_LATCHED_S = ParameterSpec(9, 5.0, ge=0.0, le=3600.0, units="s")
    LATCHED_POSE_FIXED = ParameterSpec(
        10, True, description="latched: the last pose read in LATCHED/MAPPING stays valid"
    )
    VOXEL_M = ParameterSpec(11, 0.02, ge=0.001, le=1.0, units="m", description="voxel edge")
    MAP_BANDS = ParameterSpec(12, 24, ge=1, le=255, description="coverage bins: cos θ bands")
    MAP_SECTORS = ParameterSpec(13, 48, ge=1, le=1024, description="coverage bins: azimuths")

    RANGE_M = TelemetrySpec(1, TlmType.F64, "m", "distance to the target centre")
    TARGET_SEEN = TelemetrySpec(2, TlmType.BOOL, "", "the board has a lock")
    COVERAGE = TelemetrySpec(3, TlmType.F64, "", "fraction of direction bins mapped")
    MAP_VOXELS = TelemetrySpec(4, TlmType.U64, "", "surface voxels in the map")
    FRAMES_FUSED = TelemetrySpec(5, TlmType.U64, "", "depth frames fused")
    MAP_PARTS_SENT = TelemetrySpec(6, TlmType.U64, "", "map parts downlinked")
    MAP_BAND = TelemetrySpec(7, TlmType.U64, "", "direction band of a map part")
    MAP_PART = TelemetrySpec(8, TlmType.RECORD, "", "the band's direction bins as bits")
    VISION_FAILURES = TelemetrySpec(9, TlmType.U64, "", "invalid pose or depth readings")

    FRAME_FUSED = EventSpec(1, Severity.DEBUG, "depth frame {frame} fused: coverage {cov:.3f}")
    VISION_INVALID = EventSpec(2, Severity.WARNING, "vision reading invalid: {fault}")

    def __init__(
        self, core: FlightCore, vision: VisionBoard | None, link: PacketLink | None = None
    ) -> None:
        super().__init__(core.services)
        self.core = core
        self.vision = vision
        self.link = link
        self.map = self._new_map()
        self.pose: PoseReading | None = None
        #: last valid pose read while latched (LATCHED, MAPPING): the fixed relative pose
        self.latched_pose: PoseReading | None = None
        self.frames = 0
        self.failures = 0
        self.parts_sent = 0
        self._next_part = 0
        self._pending_parts: list[int] = []
        self._last_pose = -math.inf
        self._last_depth = -math.inf
        self._last_part = -math.inf
        self._frame_requested = False
        self._held = False
        #: the last requested frame could not be fused (no frame or no pose)
        self.frame_failed = False
        self._topic = core.bus.topic(POSE_TOPIC, PoseReading)

    def _new_map(self) -> SurfaceMap:
        p = self.param
        return SurfaceMap(p(self.VOXEL_M), p(self.MAP_BANDS), p(self.MAP_SECTORS))

    def hold_frames(self) -> None:
        """The module is about to move (a crawl step): no depth frame until the next
        :meth:`request_frame`, and neither the last pose nor the latched one stands for
        where it will be."""
        self._held = True
        self.pose = None
        self.latched_pose = None

    def request_frame(self) -> None:
        """Take a depth frame at the next step, with a fresh pose (the module has moved);
        ends :meth:`hold_frames`."""
        self._held = False
        self._frame_requested = True
        self.frame_failed = False
        self.pose = None
        self.latched_pose = None

    def pose_stale(self) -> bool:
        """Whether the last pose is older than ``POSE_MAX_AGE_S`` (or there is none)."""
        now = self.clock.now_ns() * 1e-9
        return self.pose is None or now - self.pose.t_s > self.param(self.POSE_MAX_AGE_S)

    def coverage(self) -> float:
        """Fraction of the direction bins mapped."""
        return self.map.coverage()

    @command(1, NoArgs)
    def downlink_map(self, args: NoArgs) -> str:
        """Downlink every band of the map (one part per band, over the next steps)."""
        self._pending_parts = list(range(self.map.bands))
        return f"{self.map.bands} map parts queued"

    def map_file(self) -> bytes:
        """The map serialised as a map file (``hal.map_file``), for the CFDP downlink."""
        m = self.map
        return encode_map_file(
            MapFile(
                self.core.config.module_id,
                m.voxel_m,
                self.clock.now_ns() * 1e-9,
                m.points(),
                m.counts(),
                m.bins,
            )
        )

    @command(2, NoArgs)
    def reset_map(self, args: NoArgs) -> str:
        """Forget the map."""
        self.map = self._new_map()
        return "map cleared"

    def _fail(self, fault: str) -> None:
        self.failures += 1
        self.set_tlm(self.VISION_FAILURES, self.failures)
        if self.failures == 1 or self.failures % 50 == 0:
            self.emit(self.VISION_INVALID, fault=fault)

    def read_pose(self) -> PoseReading | None:
        """Read, publish and return the pose (None if invalid)."""
        assert self.vision is not None
        pose = self.vision.read_pose()
        self.set_tlm(self.TARGET_SEEN, pose.target_seen)
        if not pose.valid:
            if pose.fault.value != "none":
                self._fail(pose.fault.value)
            return None
        self.pose = pose
        if self.core.modes.mode in _LATCHED:
            self.latched_pose = pose
        self.set_tlm(self.RANGE_M, float(np.linalg.norm(pose.r_C_m)))
        self.core.bus.publish(self._topic, pose)
        return pose

    def fuse(self, frame: DepthFrame, pose: PoseReading) -> int:
        """Fuse one depth frame seen from ``pose``; returns the points fused."""
        p_C = depth_points_C(frame)
        if not len(p_C):
            return 0
        r = quat.matrix(quat.normalize(np.asarray(pose.q_CT, dtype=float)))
        p_T = (p_C - np.asarray(pose.r_C_m)) @ r  # row-wise R(q_CT)ᵀ (p − r)
        self.map.add(p_T)
        self.frames += 1
        cov = self.coverage()
        self.set_tlm(self.COVERAGE, cov)
        self.set_tlm(self.MAP_VOXELS, len(self.map))
        self.set_tlm(self.FRAMES_FUSED, self.frames)
        self.emit(self.FRAME_FUSED, frame=frame.frame_id, cov=cov)
        return len(p_C)

    def send_part(self, band: int, t_s: float) -> bool:
        """Downlink one band of the map's direction bins."""
        if self.link is None:
            return False
        bits = self.map.band_bits(band)
        samples = [
            (self.gid(self.MAP_BAND), "u8", band),
            (self.gid(self.MAP_PART), "bytes", bits),
            (self.gid(self.COVERAGE), "f64", self.coverage()),
        ]
        ok = self.link.send_housekeeping(t_s, samples, MAP_SID).ok
        if ok:
            self.parts_sent += 1
            self.set_tlm(self.MAP_PARTS_SENT, self.parts_sent)
        return ok

    def _take_frame(self, now: float) -> bool:
        """Read a depth frame and fuse it with a pose of its moment; whether it was."""
        assert self.vision is not None
        frame = self.vision.read_depth_frame()
        if not frame.valid:
            self._fail(frame.fault.value)
            return False
        pose = self.pose
        if pose is None or now - pose.t_s > self.param(self.POSE_MAX_AGE_S):
            pose = self.read_pose()
        if pose is None and self.param(self.LATCHED_POSE_FIXED):
            pose = self.latched_pose
        if pose is None:
            return False
        self.fuse(frame, pose)
        return True

    def step(self) -> None:
        """Pose at the phase's rate; depth frames and map parts in MAPPING."""
        if self.vision is None:
            return
        mode = self.core.modes.mode
        now = self.clock.now_ns() * 1e-9
        period = (
            self.param(self.POSE_PERIOD_S) if mode in _FAST
            else self.param(self.POSE_PERIOD_SLOW_S) if mode in _SLOW
            else self.param(self.POSE_PERIOD_LATCHED_S) if mode in _LATCHED else None
        )  # fmt: skip
        if period is not None and now - self._last_pose >= period:
            self._last_pose = now
            self.read_pose()
        if self._pending_parts:
            self.send_part(self._pending_parts.pop(0), now)
        if mode is not Mode.MAPPING or self._held:
            return
        if self._frame_requested or now - self._last_depth >= self.param(self.DEPTH_PERIOD_S):
            requested, self._frame_requested = self._frame_requested, False
            self._last_depth = now
            fused = self._take_frame(now)
            self.frame_failed = requested and not fused
        if now - self._last_part >= self.param(self.DOWNLINK_PERIOD_S):
            self._last_part = now
            self.send_part(self._next_part, now)
            self._next_part = (self._next_part + 1) % self.map.bands
