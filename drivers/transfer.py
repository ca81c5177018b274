"""Multi-frame transfers: a large blob (depth frame, point cloud) in numbered chunks.

The sender announces ``TransferHeader`` (transfer id, total length, chunk size, number of
chunks, CRC-32 of the whole blob), then sends chunks ``0..n_chunks-1``; each chunk is a
frame of its own (with its own CRC-16 from the framing). The receiver keeps chunks by
index, can name the missing ones (to ask again), and accepts the blob only when the
length and the CRC-32 (crcmod predefined ``"crc-32"``, the zlib/Ethernet CRC, check value
0xCBF43926) match.
"""

from __future__ import annotations

from dataclasses import dataclass

import crcmod.predefined

from drivers.errors import TransferError

CRC32 = crcmod.predefined.mkPredefinedCrcFun("crc-32")
#: Largest blob a receiver accepts, bytes.
MAX_TRANSFER = 16 * 1024 * 1024


@dataclass(frozen=True, slots=True)
class TransferHeader:
    """Announcement of one transfer."""

    transfer_id: int
    total_len: int
    chunk_size: int
    n_chunks: int
    crc32: int

    def validate(self) -> None:
        """Raise TransferError unless the fields are consistent."""
        if not 0 <= self.total_len <= MAX_TRANSFER:
            raise TransferError(f"total_len {self.total_len} outside 0..{MAX_TRANSFER}")
        if self.chunk_size <= 0:
            raise TransferError(f"chunk_size {self.chunk_size} must be positive")
        expected = -(-self.total_len // self.chunk_size)
        if self.n_chunks != expected:
            raise TransferError(
                f"n_chunks {self.n_chunks} inconsistent with total_len {self.total_len} "
                f"and chunk_size {self.chunk_size} (expected {expected})"
            )


def make_transfer(
    transfer_id: int, blob: bytes, chunk_size: int
) -> tuple[TransferHeader, list[bytes]]:
    """Header and chunks for sending ``blob``."""
    chunks = [blob[i : i + chunk_size] for i in range(0, len(blob), chunk_size)]
    header = TransferHeader(transfer_id, len(blob), chunk_size, len(chunks), CRC32(blob))
    header.validate()
    return header, chunks


class Reassembler:
    """Collects the chunks of one transfer."""

    __slots__ = ("_chunks", "_count", "duplicates", "header")

    def __init__(self, header: TransferHeader) -> None:
        header.validate()
        self.header = header
        self._chunks: list[bytes | None] = [None] * header.n_chunks
        self._count = 0
        self.duplicates = 0

    def add(self, index: int, data: bytes) -> None:
        """Store chunk ``index``. Raises TransferError for a bad index or length."""
        h = self.header
        if not 0 <= index < h.n_chunks:
            raise TransferError(f"chunk index {index} outside 0..{h.n_chunks - 1}")
        last = index == h.n_chunks - 1
        size = h.total_len - h.chunk_size * (h.n_chunks - 1) if last else h.chunk_size
        if len(data) != size:
            raise TransferError(f"chunk {index} has {len(data)} bytes, expected {size}")
        if self._chunks[index] is None:
            self._count += 1
        else:
            self.duplicates += 1
        self._chunks[index] = bytes(data)

    def missing(self) -> list[int]:
        """Indexes not received yet."""
        return [i for i, c in enumerate(self._chunks) if c is None]

    @property
    def complete(self) -> bool:
        """All chunks received."""
        return self._count == self.header.n_chunks

    def assemble(self) -> bytes:
        """The blob; raises TransferError when incomplete or the CRC-32 fails."""
        if not self.complete:
            raise TransferError(f"transfer incomplete: missing chunks {self.missing()[:10]}")
        blob = b"".join(c for c in self._chunks if c is not None)
        if CRC32(blob) != self.header.crc32:
            raise TransferError(
                f"transfer CRC-32 mismatch: header 0x{self.header.crc32:08x}, "
                f"data 0x{CRC32(blob):08x}"
            )
        return blob
