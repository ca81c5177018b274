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
        """What is already buffered, else wait up to ``timeout_s`` for the first byte."""
        try:
            waiting = self._port.in_waiting
            if waiting:
                return bytes(self._port.read(min(waiting, max_bytes)))
            if self._port.timeout != timeout_s:
                self._port.timeout = timeout_s
            first = self._port.read(1)
            if not first:
                return b""
            more = min(self._port.in_waiting, max_bytes - 1)
            return bytes(first) + (bytes(self._port.read(more)) if more > 0 else b"")
        except (serial.SerialException, OSError, ValueError) as error:
            raise TransportError(f"serial read failed: {error}") from error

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
