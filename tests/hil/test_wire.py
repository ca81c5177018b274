"""Pacing of the bench's wires (``sim.bench.wire``), on a hand-driven clock.

References: a UART at ``baud`` carries one 8N1 byte per 10/baud s, in order, never
faster; a CAN bus carries one frame at a time, each for its frame time
(``sim.bench.timing``), so frames end no earlier than the previous end plus their own
time, and the bus load is the sum of frame times over the elapsed time.
"""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hal.transport import CanFilter, CanFrame
from sim.bench.timing import can_frame_time_s
from sim.bench.wire import CanHub, PacedStream


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


class RawStream:
    """The raw port: ``incoming`` is what the far end wrote, ``written`` what we wrote."""

    def __init__(self) -> None:
        self.incoming = bytearray()
        self.written = bytearray()

    def read(self, max_bytes: int, timeout_s: float) -> bytes:
        out = bytes(self.incoming[:max_bytes])
        del self.incoming[:max_bytes]
        return out

    def write(self, data: bytes) -> None:
        self.written += data

    def flush(self) -> None:
        pass

    def discard_input(self) -> None:
        pass

    def close(self) -> None:
        pass


chunks = st.lists(
    st.tuples(st.floats(0.0, 0.01), st.binary(min_size=1, max_size=64)), min_size=1, max_size=20
)


@settings(max_examples=50, deadline=None)
@given(chunks, st.sampled_from([9600, 115200, 921600]))
def test_uart_never_faster_than_baud_and_in_order(writes: list, baud: int) -> None:
    """Bytes reach the device in order, at most (t − t_first)·baud/10 of them by time t,
    and all of them by t_first + total·10/baud once the line was never idle."""
    clock, raw = Clock(), RawStream()
    s = PacedStream(raw, baud, clock)
    bt = 10 / baud
    sent, got = b"", b""
    t_first = None
    for dt, data in writes:
        clock.t += dt
        raw.incoming += data
        sent += data
        t_first = clock.t if t_first is None else t_first
        got += s.read(1 << 20, 0.0)
        assert len(got) <= (clock.t - t_first) / bt + 1e-6
    clock.t += len(sent) * bt + 1.0
    got += s.read(1 << 20, 0.0)
    assert got == sent
    assert s.stats(clock.t)["bytes_to_device"] == len(sent)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.binary(min_size=1, max_size=300), min_size=1, max_size=8))
def test_uart_device_output_paced(replies: list) -> None:
    """Bytes the emulator writes go out at the baud rate: a burst written at t = 0 is on
    the other end completely at total·10/baud and not a byte earlier than its time."""
    clock, raw = Clock(), RawStream()
    s = PacedStream(raw, 115200, clock)
    bt = 10 / 115200
    total = sum(len(r) for r in replies)
    for r in replies:
        s.write(r)
    for k in range(1, 20):
        clock.t = k * total * bt / 20
        s.pump()
        assert len(raw.written) <= clock.t / bt + 1e-6
    clock.t = total * bt + 1e-9
    s.pump()
    assert bytes(raw.written) == b"".join(replies)
    stats = s.stats(clock.t)
    assert stats["utilisation_from_device"] == pytest.approx(1.0, rel=1e-4)


def test_unpaced_stream_passes_through() -> None:
    """``pace=False`` (a real UART paces itself): bytes pass at once."""
    clock, raw = Clock(), RawStream()
    s = PacedStream(raw, 9600, clock, pace=False)
    raw.incoming += b"x" * 1000
    assert s.read(4096, 0.0) == b"x" * 1000


class FakeBus:
    def __init__(self) -> None:
        self.rx: list[CanFrame] = []
        self.sent: list[tuple[float, CanFrame]] = []
        self.clock: Clock | None = None

    def receive(self, timeout_s: float) -> CanFrame | None:
        return self.rx.pop(0) if self.rx else None

    def send(self, frame: CanFrame) -> None:
        assert self.clock is not None
        self.sent.append((self.clock.t, frame))

    def set_filters(self, filters: object) -> None:
        pass

    def close(self) -> None:
        pass


@settings(max_examples=30, deadline=None)
@given(st.lists(st.integers(0, 8), min_size=1, max_size=30))
def test_can_frames_serialised_on_the_bus(sizes: list[int]) -> None:
    """Requests arriving together are delivered one frame time apart; each reply is sent
    only after the bus carried it; bus load = Σ frame time / elapsed; unrouted frames
    (matching no node) are counted and not delivered."""
    clock, bus = Clock(), FakeBus()
    bus.clock = clock
    hub = CanHub(bus, 500_000, clock)
    node = hub.node("dev")
    node.set_filters([CanFilter(0x100, 0x7F0)])
    bus.rx = [CanFrame(0x100, bytes(n)) for n in sizes] + [CanFrame(0x700, b"")]
    hub.pump(0.0)
    assert hub.frames_unrouted == 1
    ends = []
    end = 0.0
    for n in sizes:
        end += can_frame_time_s(n, 500_000)
        ends.append(end)
    delivered = []
    for t in [e - 1e-9 for e in ends] + [ends[-1] + 1e-9]:
        clock.t = t
        hub.pump(t)
        while (f := node.receive(0.0)) is not None:
            delivered.append((t, f))
    assert [f.data for _, f in delivered] == [bytes(n) for n in sizes]
    for (t, _), e in zip(delivered, ends, strict=True):
        assert t >= e - 1e-9
    # replies: queued at once, sent back to back after the requests
    for n in sizes:
        node.send(CanFrame(0x110, bytes(n)))
    clock.t = 10.0
    hub.pump(10.0)
    assert len(bus.sent) == len(sizes)
    busy = 2 * sum(can_frame_time_s(n, 500_000) for n in sizes)
    assert hub.stats(10.0)["bus_load"] == pytest.approx(busy / 10.0)
    assert hub.stats(10.0)["bus_load_peak"] <= 1.0 + 1e-9


def test_can_overload_peak_is_full_bus() -> None:
    """1000 frames arriving at once (8 bytes, 500 kbit/s: 0.27 s of bus time): the bus
    is 100 % busy in every window it is carrying them, never more."""
    clock, bus = Clock(), FakeBus()
    bus.clock = clock
    hub = CanHub(bus, 500_000, clock, window_s=0.05)
    hub.node("dev").set_filters(None)
    bus.rx = [CanFrame(0x100, bytes(8)) for _ in range(1000)]
    hub.pump(0.0)
    stats = hub.stats(1.0)
    assert stats["bus_load_peak"] == pytest.approx(1.0)
    assert stats["max_backlog_s"] == pytest.approx(1000 * can_frame_time_s(8, 500_000))
