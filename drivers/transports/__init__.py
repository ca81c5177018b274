"""Transports implementing ``hal.transport``: serial (pyserial), CAN (python-can), a raw
file descriptor (pty master on the bench), and in-memory pipes for in-process emulators."""

from drivers.transports.can_bus import CanBusConfig, PythonCanBus
from drivers.transports.fd_stream import FdByteStream
from drivers.transports.memory import MemoryByteStream, MemoryCanBus, MemoryCanHub, stream_pair
from drivers.transports.serial_port import SerialByteStream

__all__ = [
    "CanBusConfig",
    "FdByteStream",
    "MemoryByteStream",
    "MemoryCanBus",
    "MemoryCanHub",
    "PythonCanBus",
    "SerialByteStream",
    "stream_pair",
]
