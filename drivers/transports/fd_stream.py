"""Byte stream on a raw POSIX file descriptor (e.g. the master side of a pty pair, where
a bench emulator sits while the driver opens the slave with pyserial)."""

from __future__ import annotations

import contextlib
import os
import select

from hal.transport import TransportError


class FdByteStream:
    """``hal.transport.ByteStream`` on a file descriptor (owned: ``close`` closes it)."""

    __slots__ = ("_fd",)

    def __init__(self, fd: int) -> None:
        self._fd = fd

    def write(self, data: bytes) -> None:
        """Write all of ``data``."""
        view = memoryview(data)
        try:
            while view:
                n = os.write(self._fd, view)
                view = view[n:]
        except OSError as error:
            raise TransportError(f"write to fd {self._fd} failed: {error}") from error

    def read(self, max_bytes: int, timeout_s: float) -> bytes:
        """Up to ``max_bytes``; ``b""`` when nothing arrives within ``timeout_s``."""
        try:
            ready, _, _ = select.select([self._fd], [], [], max(timeout_s, 0.0))
            return os.read(self._fd, max_bytes) if ready else b""
        except OSError as error:
            raise TransportError(f"read from fd {self._fd} failed: {error}") from error

    def flush(self) -> None:
        """Writes are unbuffered."""

    def discard_input(self) -> None:
        """Read and drop whatever is pending."""
        while self.read(4096, 0.0):
            pass

    def close(self) -> None:
        """Close the descriptor."""
        with contextlib.suppress(OSError):
            os.close(self._fd)
