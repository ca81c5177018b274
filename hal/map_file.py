"""The map file: one module's surface map as bytes, written on board and read on the ground.

This is the one definition of the format (``hal`` is the layer both the flight apps and
the ground may import). All fields big-endian::

    offset      size        field
    0           8           magic b"BOLASMAP"
    8           2           version (u16) = 1
    10          2           module (u16)
    12          4           voxel edge, m (f32)
    16          2           coverage bands (u16), 1..1024
    18          2           coverage sectors (u16), 1..1024
    20          4           n, surface points (u32), <= MAX_POINTS
    24          8           map time, s (f64)
    32          12 n        points (n, 3) f32, metres, in the target frame T
    32 + 12 n   4 n         points fused into each voxel (u32)
    …           ⌈b·s/8⌉     direction-bin coverage, bands × sectors row-major, MSB first
    end - 4     4           CRC-32 (zlib / ISO-HDLC) of every byte before it

Coverage bins and points are as in ``fsw.apps.surface_map``. :func:`decode_map_file` checks
every field and raises :class:`MapFileError` naming what is wrong.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass

import numpy as np

MAGIC = b"BOLASMAP"
VERSION = 1
MAX_POINTS = 4_000_000
_HEAD = struct.Struct(">8sHHfHHId")


class MapFileError(ValueError):
    """A map file that does not decode (the message names the field)."""


@dataclass(frozen=True, slots=True)
class MapFile:
    """A decoded map: ``points_T`` (n, 3) m, ``counts`` (n,), ``bins`` (bands, sectors)."""

    module: int
    voxel_m: float
    t_s: float
    points_T: np.ndarray
    counts: np.ndarray
    bins: np.ndarray

    @property
    def coverage(self) -> float:
        """Fraction of the direction bins holding a surface point."""
        return float(self.bins.mean()) if self.bins.size else 0.0


def encode_map_file(m: MapFile) -> bytes:
    """The bytes of ``m`` (layout in the module docstring)."""
    pts = np.asarray(m.points_T, dtype=">f4").reshape(-1, 3)
    counts = np.asarray(m.counts, dtype=">u4").reshape(-1)
    bins = np.asarray(m.bins, dtype=bool)
    if bins.ndim != 2 or not (1 <= bins.shape[0] <= 1024 and 1 <= bins.shape[1] <= 1024):
        raise MapFileError(f"coverage bins shape {bins.shape}: need (1..1024, 1..1024)")
    if len(counts) != len(pts) or len(pts) > MAX_POINTS:
        raise MapFileError(f"{len(pts)} points with {len(counts)} counts (max {MAX_POINTS})")
    head = _HEAD.pack(
        MAGIC, VERSION, m.module, m.voxel_m, bins.shape[0], bins.shape[1], len(pts), m.t_s
    )
    body = head + pts.tobytes() + counts.tobytes() + np.packbits(bins.reshape(-1)).tobytes()
    return body + struct.pack(">I", zlib.crc32(body))


def decode_map_file(data: bytes) -> MapFile:
    """Parse and check a map file; raises MapFileError naming the first fault."""
    data = bytes(data)
    if len(data) < _HEAD.size + 4:
        raise MapFileError(f"{len(data)} bytes: shorter than the {_HEAD.size + 4}-byte minimum")
    magic, version, module, voxel_m, bands, sectors, n, t_s = _HEAD.unpack_from(data)
    if magic != MAGIC:
        raise MapFileError(f"magic {magic!r} is not {MAGIC!r}: not a Bolas map file")
    if version != VERSION:
        raise MapFileError(f"version {version} not supported (this reader knows {VERSION})")
    if not (np.isfinite(voxel_m) and voxel_m > 0.0):
        raise MapFileError(f"voxel edge {voxel_m!r} m must be finite and > 0")
    if not (1 <= bands <= 1024 and 1 <= sectors <= 1024):
        raise MapFileError(f"coverage bins {bands} x {sectors}: each must be 1..1024")
    if n > MAX_POINTS:
        raise MapFileError(f"{n} points: more than {MAX_POINTS}")
    n_bits = -(-bands * sectors // 8)
    size = _HEAD.size + 16 * n + n_bits + 4
    if len(data) != size:
        raise MapFileError(f"{len(data)} bytes, expected {size} for {n} points")
    (crc,) = struct.unpack_from(">I", data, size - 4)
    if zlib.crc32(data[: size - 4]) != crc:
        raise MapFileError(f"CRC-32 {crc:#010x} does not match the content")
    off = _HEAD.size
    pts = np.frombuffer(data, ">f4", 3 * n, off).reshape(n, 3).astype(float)
    counts = np.frombuffer(data, ">u4", n, off + 12 * n).astype(np.int64)
    bits = np.frombuffer(data, np.uint8, n_bits, off + 16 * n)
    bins = np.unpackbits(bits)[: bands * sectors].reshape(bands, sectors).astype(bool)
    if not np.all(np.isfinite(pts)):
        raise MapFileError("a surface point is not finite")
    return MapFile(int(module), float(voxel_m), float(t_s), pts, counts, bins)
