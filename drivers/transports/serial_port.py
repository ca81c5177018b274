"""Serial byte stream over pyserial: any URL ``serial.serial_for_url`` accepts
(``/dev/ttyUSB0``, ``/dev/pts/N``, ``loop://``, ``socket://host:port``, ``rfc2217://…``)."""

from __future__ import annotations

from typing import Any

import serial

from hal.transport import TransportError


class SerialByteStream:
    """``hal.transport.ByteStream`` on a pyserial port."""

    __slots__ = ("_port",)

    def __init__(self, port: serial.SerialBase) -> None:
        self._port = port

    @classmethod
    def open(cls, url: str, baudrate: int = 115200, **kwargs: Any) -> SerialByteStream:
        """Open ``url`` (see module docstring) at ``baudrate`` (8N1 unless ``kwargs`` say)."""
        try:
            port = serial.serial_for_url(url, baudrate=baudrate, timeout=0, **kwargs)
        except (serial.SerialException, OSError, ValueError) as error:
            raise TransportError(f"cannot open serial port {url!r}: {error}") from error
        return cls(port)

    @property
    def port(self) -> serial.SerialBase:
        """The underlying pyserial object."""
        return self._port

    def write(self, data: bytes) -> None:
        """Write all of ``data``."""
        try:
            self._port.write(data)
        except (serial.SerialException, OSError, ValueError) as error:
            raise TransportError(f"serial write failed: {error}") from error

    def read(self, max_bytes: int, timeout_s: float) -> bytes:
        """What is already there (up to ``max_bytes``); if nothing, wait up to
        ``timeout_s`` for the first byte and return it with whatever followed it.

        Works the same on device paths, ``loop://`` and ``socket://`` (whose
        ``in_waiting`` only says 0 or 1): a non-blocking read takes all that is buffered.
        """
        try:
            data = self._read_now(max_bytes)
            if data or timeout_s <= 0.0:
                return data
            self._set_timeout(timeout_s)
            first = bytes(self._port.read(1))
            if not first:
                return b""
            return first + self._read_now(max_bytes - 1)
        except (serial.SerialException, OSError, ValueError) as error:
            raise TransportError(f"serial read failed: {error}") from error

    def _read_now(self, max_bytes: int) -> bytes:
        if max_bytes <= 0:
            return b""
        self._set_timeout(0)
        return bytes(self._port.read(max_bytes))

    def _set_timeout(self, timeout_s: float) -> None:
        if self._port.timeout != timeout_s:
            self._port.timeout = timeout_s

    def flush(self) -> None:
        """Wait until all output is written."""
        try:
            self._port.flush()
        except (serial.SerialException, OSError, ValueError) as error:
            raise TransportError(f"serial flush failed: {error}") from error

    def discard_input(self) -> None:
        """Drop buffered input."""
        try:
            self._port.reset_input_buffer()
        except (serial.SerialException, OSError, ValueError) as error:
            raise TransportError(f"serial reset failed: {error}") from error

    def close(self) -> None:
        """Close the port."""
        self._port.close()
