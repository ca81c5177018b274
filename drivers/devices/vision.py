"""Vision board driver (serial: COBS + CRC-16 frames, ``drivers.protocols.vision``)."""

from __future__ import annotations

import math

import numpy as np

from drivers.errors import ProtocolError
from drivers.link import Clock, LinkPolicy, SerialLink, SerialReply
from drivers.protocols import vision as vp
from drivers.transfer import Reassembler
from hal.devices.vision import DepthFrame, PointCloud, PoseReading
from hal.health import DeviceHealth, Fault
from hal.transport import ByteStream, TransportError

#: A pose farther than this is not plausible for the vision board, metres.
MAX_RANGE_M = 100.0
#: |q| may differ from 1 by this much before the pose is flagged.
QUAT_NORM_TOL = 1e-3


class VisionDriver:
    """``hal.devices.VisionBoard`` over a byte stream.

    Frames arrive as a multi-frame transfer: XFER_START then CHUNKs. Missing chunks are
    asked for again with GET_CHUNKS (one attempt per retry); a transfer whose CRC-32 fails
    is restarted from GET_FRAME; when the attempts run out the frame comes back invalid
    with ``Fault.INCOMPLETE`` (or ``TIMEOUT`` when nothing arrived at all).
    """

    def __init__(self, stream: ByteStream, clock: Clock, policy: LinkPolicy | None = None):
        self.link = SerialLink(stream, clock, policy)
        self.transfers_ok = 0
        self.transfers_failed = 0
        self.chunks_requested_again = 0

    @property
    def health(self) -> DeviceHealth:
        """Link counters and state."""
        return self.link.health

    def _now(self) -> float:
        return self.link.tracker.clock()

    def read_pose(self) -> PoseReading:
        """Latest relative pose; flagged when out of range (see module constants)."""
        reply = self.link.exchange(vp.GET_POSE, b"", lambda r: r.kind in (vp.POSE, vp.NACK))
        if isinstance(reply, Fault):
            return PoseReading(t_s=self._now(), valid=False, fault=reply)
        t = self.link.health.last_reply_t_s
        if reply.kind == vp.NACK:
            self.link.tracker.flag(Fault.DEVICE_ERROR)
            return PoseReading(t_s=t, valid=False, fault=Fault.DEVICE_ERROR)
        try:
            m = vp.decode_pose(reply.body)
        except ProtocolError:
            self.link.health.corrupt_frames += 1
            self.link.tracker.flag(Fault.CORRUPT)
            return PoseReading(t_s=t, valid=False, fault=Fault.CORRUPT)
        flags = []
        rx, ry, rz = m.r_C_m
        qx, qy, qz, qw = m.q_CT
        # finite and within range (NaN fails the comparison; inf gives an inf norm)
        if not math.sqrt(rx * rx + ry * ry + rz * rz) <= MAX_RANGE_M:
            flags.append("r_C_m")
        if not abs(math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw) - 1.0) <= QUAT_NORM_TOL:
            flags.append("q_CT")
        if not (math.isfinite(m.quality) and 0.0 <= m.quality <= 1.0):
            flags.append("quality")
        if flags:
            self.link.tracker.flag(Fault.OUT_OF_RANGE)
            return PoseReading(
                t_s=t, valid=False, fault=Fault.OUT_OF_RANGE, flags=tuple(flags),
                target_seen=m.target_seen,
            )  # fmt: skip
        return PoseReading(
            t_s=t, valid=m.target_seen, r_C_m=np.array(m.r_C_m), q_CT=np.array(m.q_CT),
            quality=m.quality,
            target_seen=m.target_seen,
        )  # fmt: skip

    def _transfer(self, frame_kind: int) -> tuple[vp.StartMsg, bytes] | Fault:
        link, tracker = self.link, self.link.tracker
        state: dict[str, object] = {"start": None, "reasm": None, "nack": False}
        got_anything = False

        def take(replies: list[SerialReply]) -> bool:
            r = replies[-1]
            try:
                if r.kind == vp.XFER_START:
                    start = vp.decode_start(r.body)
                    if start.frame_kind == frame_kind:
                        state["start"], state["reasm"] = start, Reassembler(start.header)
                elif r.kind == vp.CHUNK and state["reasm"] is not None:
                    reasm = state["reasm"]
                    assert isinstance(reasm, Reassembler)
                    tid, index, data = vp.decode_chunk(r.body)
                    if tid == reasm.header.transfer_id:
                        reasm.add(index, data)
                elif r.kind == vp.NACK:
                    state["nack"] = True
                    return True
            except ProtocolError:
                link.health.corrupt_frames += 1
            reasm = state["reasm"]
            return isinstance(reasm, Reassembler) and reasm.complete

        for attempt in range(tracker.attempts):
            if attempt:
                link.health.retries += 1
            reasm = state["reasm"]
            try:
                if isinstance(reasm, Reassembler) and reasm.missing():
                    missing = reasm.missing()[:400]
                    self.chunks_requested_again += len(missing)
                    seq = link.send(
                        vp.GET_CHUNKS, vp.encode_get_chunks(reasm.header.transfer_id, missing)
                    )
                    n_expected = len(missing)
                else:
                    state["start"] = state["reasm"] = None
                    seq = link.send(vp.GET_FRAME, bytes([frame_kind]))
                    n_expected = 64
                replies = link.collect(seq, take, max_reads=link.tracker.policy.max_reads
                                       + 4 * n_expected)  # fmt: skip
            except TransportError:
                tracker.failed(Fault.TRANSPORT)
                return Fault.TRANSPORT
            got_anything = got_anything or bool(replies)
            if state["nack"]:
                tracker.succeeded()
                tracker.flag(Fault.DEVICE_ERROR)
                return Fault.DEVICE_ERROR
            reasm = state["reasm"]
            if isinstance(reasm, Reassembler) and reasm.complete:
                try:
                    blob = reasm.assemble()
                except ProtocolError:
                    link.health.corrupt_frames += 1
                    state["reasm"] = None  # CRC-32 failed: start over
                    continue
                start = state["start"]
                assert isinstance(start, vp.StartMsg)
                tracker.succeeded()
                self.transfers_ok += 1
                return start, blob
            link.health.timeouts += 1
        self.transfers_failed += 1
        fault = Fault.INCOMPLETE if got_anything else Fault.TIMEOUT
        tracker.failed(fault)
        return fault

    def read_depth_frame(self) -> DepthFrame:
        """One depth frame (metres, NaN where no return)."""
        result = self._transfer(vp.FRAME_DEPTH)
        if isinstance(result, Fault):
            return DepthFrame(t_s=self._now(), valid=False, fault=result)
        start, blob = result
        fx, fy, cx, cy = start.intrinsics
        return DepthFrame(
            t_s=self.link.health.last_reply_t_s,
            depth_m=vp.blob_to_depth(blob, start.width, start.height),
            frame_id=start.frame_id, fx_px=fx, fy_px=fy, cx_px=cx, cy_px=cy,
        )  # fmt: skip

    def read_point_cloud(self) -> PointCloud:
        """One point cloud; points not finite or behind the camera flag it invalid."""
        result = self._transfer(vp.FRAME_POINTS)
        if isinstance(result, Fault):
            return PointCloud(t_s=self._now(), valid=False, fault=result)
        start, blob = result
        pts = vp.blob_to_points(blob)
        t = self.link.health.last_reply_t_s
        if not (np.all(np.isfinite(pts)) and np.all(pts[:, 2] > 0.0)):
            self.link.tracker.flag(Fault.OUT_OF_RANGE)
            return PointCloud(
                t_s=t, valid=False, fault=Fault.OUT_OF_RANGE, flags=("points_C_m",),
                frame_id=start.frame_id,
            )  # fmt: skip
        return PointCloud(t_s=t, points_C_m=pts, frame_id=start.frame_id)
