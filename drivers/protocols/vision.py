"""Vision board messages (serial, COBS + CRC-16 frames, see ``drivers.framing``).

Every payload is ``kind`` (u8), ``seq`` (u8), body; little-endian throughout.

| kind | direction | body |
|---|---|---|
| 0x01 GET_POSE | host → board | — |
| 0x81 POSE | board → host | flags u8 (bit0 target seen), r_C_m 3×f32, q_CT 4×f32, quality f32 |
| 0x02 GET_FRAME | host → board | kind u8 (0 depth image, 1 point cloud) |
| 0x82 XFER_START | board → host | see below |
| 0x83 CHUNK | board → host | transfer_id u16, index u16, data |
| 0x03 GET_CHUNKS | host → board | transfer_id u16, then u16 indexes to resend |
| 0x7F NACK | board → host | request kind u8, error code u8 |

XFER_START body: transfer_id u16, frame kind u8, width u16, height u16, chunk_size u16,
n_chunks u16, total_len u32, crc32 u32, frame_id u32, then fx, fy, cx, cy as 4×f32.

Depth image blob: ``height × width`` u16, row-major, millimetres of z-depth, 0 = no
return. Point cloud blob: N × 3 f32 (x, y, z in the camera frame, metres).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from drivers.errors import MessageError
from drivers.transfer import TransferHeader

GET_POSE = 0x01
GET_FRAME = 0x02
GET_CHUNKS = 0x03
POSE = 0x81
XFER_START = 0x82
CHUNK = 0x83
NACK = 0x7F

FRAME_DEPTH = 0
FRAME_POINTS = 1

NACK_UNKNOWN = 1
NACK_BAD_ARGS = 2
NACK_NO_TRANSFER = 3

#: Chunk payload size, bytes (fits a COBS frame with room to spare).
CHUNK_SIZE = 240
DEPTH_SCALE_M = 0.001

_POSE = struct.Struct("<B3f4ff")
_START = struct.Struct("<HBHHHHIII4f")
_CHUNK_HEAD = struct.Struct("<HH")


@dataclass(frozen=True, slots=True)
class PoseMsg:
    """Decoded POSE body."""

    target_seen: bool
    r_C_m: tuple[float, float, float]
    q_CT: tuple[float, float, float, float]
    quality: float


@dataclass(frozen=True, slots=True)
class StartMsg:
    """Decoded XFER_START body."""

    header: TransferHeader
    frame_kind: int
    width: int
    height: int
    frame_id: int
    intrinsics: tuple[float, float, float, float]


def encode_pose(m: PoseMsg) -> bytes:
    """POSE body."""
    return _POSE.pack(int(m.target_seen), *m.r_C_m, *m.q_CT, m.quality)


def decode_pose(body: bytes) -> PoseMsg:
    """POSE body → PoseMsg (MessageError on a wrong length)."""
    if len(body) != _POSE.size:
        raise MessageError(f"POSE body of {len(body)} bytes, expected {_POSE.size}")
    v = _POSE.unpack(body)
    return PoseMsg(bool(v[0] & 1), (v[1], v[2], v[3]), (v[4], v[5], v[6], v[7]), v[8])


def encode_start(m: StartMsg) -> bytes:
    """XFER_START body."""
    h = m.header
    return _START.pack(
        h.transfer_id, m.frame_kind, m.width, m.height, h.chunk_size, h.n_chunks,
        h.total_len, h.crc32, m.frame_id, *m.intrinsics,
    )  # fmt: skip


def decode_start(body: bytes) -> StartMsg:
    """XFER_START body → StartMsg (MessageError / TransferError when inconsistent)."""
    if len(body) != _START.size:
        raise MessageError(f"XFER_START body of {len(body)} bytes, expected {_START.size}")
    tid, kind, w, h, cs, n, total, crc, fid, fx, fy, cx, cy = _START.unpack(body)
    if kind not in (FRAME_DEPTH, FRAME_POINTS):
        raise MessageError(f"XFER_START frame kind {kind}, expected 0 or 1")
    header = TransferHeader(tid, total, cs, n, crc)
    header.validate()
    if kind == FRAME_DEPTH and total != 2 * w * h:
        raise MessageError(f"depth transfer of {total} bytes for {w}×{h} pixels")
    if kind == FRAME_POINTS and total % 12:
        raise MessageError(f"point-cloud transfer of {total} bytes is not N×12")
    return StartMsg(header, kind, w, h, fid, (fx, fy, cx, cy))


def encode_chunk(transfer_id: int, index: int, data: bytes) -> bytes:
    """CHUNK body."""
    return _CHUNK_HEAD.pack(transfer_id, index) + data


def decode_chunk(body: bytes) -> tuple[int, int, bytes]:
    """CHUNK body → (transfer_id, index, data)."""
    if len(body) < _CHUNK_HEAD.size:
        raise MessageError(f"CHUNK body of {len(body)} bytes is shorter than its header")
    tid, index = _CHUNK_HEAD.unpack_from(body)
    return tid, index, body[_CHUNK_HEAD.size :]


def encode_get_chunks(transfer_id: int, indexes: list[int]) -> bytes:
    """GET_CHUNKS body."""
    return struct.pack(f"<H{len(indexes)}H", transfer_id, *indexes)


def decode_get_chunks(body: bytes) -> tuple[int, list[int]]:
    """GET_CHUNKS body → (transfer_id, indexes)."""
    if len(body) < 2 or len(body) % 2:
        raise MessageError(f"GET_CHUNKS body of {len(body)} bytes, expected 2 + 2k")
    values = struct.unpack(f"<{len(body) // 2}H", body)
    return values[0], list(values[1:])


def depth_to_blob(depth_m: np.ndarray) -> bytes:
    """(h, w) depth in metres (NaN / ≤ 0 = no return) → the u16 millimetre blob."""
    mm = np.where(np.isfinite(depth_m) & (depth_m > 0), np.round(depth_m / DEPTH_SCALE_M), 0)
    return np.clip(mm, 0, 65535).astype("<u2").tobytes()


def blob_to_depth(blob: bytes, width: int, height: int) -> np.ndarray:
    """The u16 millimetre blob → (h, w) depth in metres, NaN where no return."""
    mm = np.frombuffer(blob, dtype="<u2").reshape(height, width).astype(float)
    return np.where(mm > 0, mm * DEPTH_SCALE_M, np.nan)


def points_to_blob(points_C_m: np.ndarray) -> bytes:
    """(N, 3) points → blob of float32 triples."""
    return np.ascontiguousarray(points_C_m, dtype="<f4").tobytes()


def blob_to_points(blob: bytes) -> np.ndarray:
    """Blob → (N, 3) float64 points."""
    return np.frombuffer(blob, dtype="<f4").reshape(-1, 3).astype(float)
