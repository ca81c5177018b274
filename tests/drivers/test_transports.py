"""Transports: in-memory pair and hub, pyserial (loop://, pty), python-can (virtual)."""

from __future__ import annotations

import os

import can
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from drivers.transports import (
    CanBusConfig,
    FdByteStream,
    MemoryCanHub,
    PythonCanBus,
    SerialByteStream,
    stream_pair,
)
from hal.transport import ByteStream, CanBus, CanFilter, CanFrame, TransportError


def test_memory_pair_delivers_and_never_waits() -> None:
    """Bytes written at one end are read at the other; an empty read returns b"" at once."""
    a, b = stream_pair()
    assert isinstance(a, ByteStream)
    a.write(b"abc")
    assert b.read(2, 10.0) == b"ab"
    assert b.read(10, 10.0) == b"c"
    assert b.read(10, 10.0) == b""  # a 10 s timeout is not slept
    a.close()
    with pytest.raises(TransportError):
        a.write(b"x")


def test_memory_pair_service_hook_answers_synchronously() -> None:
    """A service hook on the far end runs on write, so the reply is there before read."""
    a, b = stream_pair()
    b.set_service(lambda: b.write(b.read(100).upper()))
    a.write(b"ping")
    assert a.read(100, 0.0) == b"PING"


def test_memory_hub_filters_and_fd_limits() -> None:
    """Frames reach the other nodes whose filters accept them; classic frames > 8 bytes
    are refused."""
    hub = MemoryCanHub(clock=lambda: 1.5)
    a, b, c = hub.node("a"), hub.node("b"), hub.node("c")
    assert isinstance(a, CanBus)
    c.set_filters([CanFilter(0x110, 0x7F0)])
    a.send(CanFrame(0x112, b"\x01"))
    a.send(CanFrame(0x200, b"\x02"))
    got_b = [b.receive(0.0), b.receive(0.0), b.receive(0.0)]
    assert [f.arbitration_id for f in got_b if f] == [0x112, 0x200]
    assert got_b[0].timestamp_s == 1.5
    assert c.receive(0.0).arbitration_id == 0x112
    assert c.receive(0.0) is None
    assert a.receive(0.0) is None  # a sender does not hear itself
    with pytest.raises(ValueError, match="exceeds 8"):
        a.send(CanFrame(0x1, bytes(9)))
    a.send(CanFrame(0x1, bytes(32), is_fd=True))
    assert len(b.receive(0.0).data) == 32


def test_serial_loop_url_roundtrip() -> None:
    """pyserial loop:// returns what was written."""
    s = SerialByteStream.open("loop://")
    s.write(b"\x00hello\x00")
    s.flush()
    assert s.read(100, 0.1) == b"\x00hello\x00"
    assert s.read(100, 0.0) == b""
    s.close()


def test_serial_pty_pair_roundtrip() -> None:
    """A pty: pyserial on the slave name, FdByteStream on the master; both directions."""
    master, slave = os.openpty()
    try:
        port = SerialByteStream.open(os.ttyname(slave))
        dev = FdByteStream(master)
        os.set_blocking(master, False)
        _raw(slave)
        port.write(b"req\x00")
        assert _read_all(dev, 4) == b"req\x00"
        dev.write(b"rep\xc0\x00")
        assert _read_all(port, 5) == b"rep\xc0\x00"
        port.close()
    finally:
        os.close(master)
        os.close(slave)


def test_serial_open_failure_is_a_transport_error() -> None:
    """Opening a port that does not exist raises TransportError naming the URL."""
    with pytest.raises(TransportError, match="/dev/does-not-exist"):
        SerialByteStream.open("/dev/does-not-exist")


def test_can_config_rejects_unknown_interface() -> None:
    """An interface python-can does not know is refused, naming it."""
    with pytest.raises(ValidationError, match="'carrier-pigeon'"):
        CanBusConfig(interface="carrier-pigeon")


def test_python_can_virtual_roundtrip_with_filters_and_fd() -> None:
    """Two python-can virtual buses on one channel: classic and FD frames pass, filters
    apply (python-can's own filtering)."""
    cfg = CanBusConfig(interface="virtual", channel="t-transport", fd=True)
    a, b = PythonCanBus.open(cfg), PythonCanBus.open(cfg)
    try:
        b.set_filters([CanFilter(0x090, 0x7F0, extended=False)])
        a.send(CanFrame(0x300, b"\x01"))
        a.send(CanFrame(0x091, bytes(range(32)), is_fd=True))
        f = b.receive(0.5)
        assert f is not None and f.arbitration_id == 0x091 and f.is_fd
        assert f.data == bytes(range(32))
        assert b.receive(0.0) is None
    finally:
        a.close()
        b.close()


@settings(max_examples=100, derandomize=True, deadline=None)
@given(st.integers(0, 0x1FFFFFFF), st.integers(0, 0x1FFFFFFF), st.integers(0, 0x1FFFFFFF),
       st.booleans(), st.booleans())  # fmt: skip
def test_filter_matches_python_can(
    arb: int, can_id: int, mask: int, ext_frame: bool, ext_filter: bool
) -> None:
    """hal CanFilter accepts exactly what python-can's filter logic accepts (reference)."""
    if not ext_frame:
        arb &= 0x7FF
    bus = can.interface.Bus(interface="virtual", channel="t-filter")
    try:
        bus.set_filters([{"can_id": can_id, "can_mask": mask, "extended": ext_filter}])
        msg = can.Message(arbitration_id=arb, is_extended_id=ext_frame)
        expected = bus._matches_filters(msg)
    finally:
        bus.shutdown()
    got = CanFilter(can_id, mask, ext_filter).matches(CanFrame(arb, b"", is_extended_id=ext_frame))
    assert got == expected


def _raw(fd: int) -> None:
    import tty

    tty.setraw(fd)


def _read_all(stream: ByteStream, n: int) -> bytes:
    out = b""
    for _ in range(50):
        out += stream.read(n - len(out), 0.05)
        if len(out) >= n:
            break
    return out
