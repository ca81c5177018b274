"""The bench's side of each wire, paced like the real link, with counters.

``PacedStream``: a ``hal.transport.ByteStream`` for a device endpoint over a raw byte
stream (the master side of a pty, or a serial port). Both directions are serialised at
the UART's byte time (``timing.serial_byte_time_s``): a byte the flight computer writes
reaches the emulator only when its 10 bit times have passed on the line after the bytes
before it, and a byte the emulator writes goes out when the line has carried it. Nothing
sleeps: ``pump(now)`` moves what is due, ``next_due(now)`` says when to call it next.

``CanHub``: the bench's one socket on a CAN channel (python-can) shared by the emulated
nodes. ``node(name)`` gives each endpoint its own ``hal.transport.CanBus`` view (own
queue, own acceptance filters). Every frame occupies the bus for its worst-case frame
time (``timing.can_frame_time_s``) on one shared timeline: a request from the flight
computer is delivered when its frame would have ended, a reply is sent when the bus has
carried it, so the bench never puts more on the channel than the configured bit rate
allows. Bus load = busy time / elapsed, reported as a mean and per-window peak.
Frames received that match no node's filters are the bench's own replies looped back by
the multicast socket (or traffic for devices not on this bench): counted, not routed.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from hal.transport import ByteStream, CanBus, CanFilter, CanFrame
from sim.bench.timing import can_frame_time_s, serial_byte_time_s


@dataclass
class _Timeline:
    """One direction of a serialised wire: bytes waiting, line free time."""

    byte_s: float
    free_at: float = 0.0
    queue: deque[tuple[float, bytes]] = field(default_factory=deque)  # (start time, bytes)
    busy_s: float = 0.0
    n_bytes: int = 0

    def push(self, now: float, data: bytes) -> None:
        start = max(now, self.free_at)
        dur = len(data) * self.byte_s
        self.free_at = start + dur
        self.busy_s += dur
        self.n_bytes += len(data)
        self.queue.append((start, data))

    def take(self, now: float) -> bytes:
        """The bytes whose last bit has passed by ``now``."""
        out = bytearray()
        q, bt = self.queue, self.byte_s
        if bt <= 0.0:  # unpaced
            while q:
                out += q.popleft()[1]
            return bytes(out)
        while q:
            start, data = q[0]
            done = int((now - start) / bt) if now > start else 0
            if done >= len(data):
                out += data
                q.popleft()
                continue
            if done > 0:
                out += data[:done]
                q[0] = (start + done * bt, data[done:])
            break
        return bytes(out)

    def next_due(self) -> float | None:
        if not self.queue:
            return None
        return self.queue[0][0] + self.byte_s


class PacedStream:
    """Device-side byte stream paced at ``baudrate`` (8N1) over ``raw``; see module doc."""

    def __init__(
        self, raw: ByteStream, baudrate: int, clock: Callable[[], float], pace: bool = True
    ) -> None:
        self.raw = raw
        self.baudrate = baudrate
        self.clock = clock
        self.pace = pace
        bt = serial_byte_time_s(baudrate) if pace else 0.0
        self.rx = _Timeline(bt)  # flight computer → device
        self.tx = _Timeline(bt)  # device → flight computer
        self._inbox = bytearray()
        self.t0 = clock()

    # ------------------------------------------------ bench loop
    def pump(self, now: float | None = None) -> None:
        """Read what the other end wrote, release what the line has carried."""
        now = self.clock() if now is None else now
        while data := self.raw.read(65536, 0.0):
            self.rx.push(now, data)
        self._inbox += self.rx.take(now)
        out = self.tx.take(now)
        if out:
            self.raw.write(out)

    def next_due(self) -> float | None:
        """When the next byte completes in either direction (None: idle)."""
        times = [t for t in (self.rx.next_due(), self.tx.next_due()) if t is not None]
        return min(times) if times else None

    def stats(self, now: float | None = None) -> dict[str, Any]:
        """Bytes and line utilisation each way."""
        now = self.clock() if now is None else now
        elapsed = max(now - self.t0, 1e-9)
        return {
            "baudrate": self.baudrate,
            "paced": self.pace,
            "bytes_to_device": self.rx.n_bytes,
            "bytes_from_device": self.tx.n_bytes,
            "utilisation_to_device": self.rx.busy_s / elapsed,
            "utilisation_from_device": self.tx.busy_s / elapsed,
        }

    # ------------------------------------------------ hal.transport.ByteStream (endpoint)
    def write(self, data: bytes) -> None:
        """Queue ``data`` on the line to the flight computer."""
        self.tx.push(self.clock(), bytes(data))
        self.pump()

    def read(self, max_bytes: int, timeout_s: float) -> bytes:
        """What has arrived (never waits: the bench loop waits for all ports at once)."""
        self.pump()
        out = bytes(self._inbox[:max_bytes])
        del self._inbox[:max_bytes]
        return out

    def flush(self) -> None:
        """Nothing to do (the bench loop sends on time)."""

    def discard_input(self) -> None:
        """Drop what has arrived."""
        self._inbox.clear()

    def close(self) -> None:
        """Close the raw stream."""
        self.raw.close()


class HubNode:
    """One emulated node's view of a ``CanHub`` (``hal.transport.CanBus``)."""

    def __init__(self, hub: CanHub, name: str) -> None:
        self.hub = hub
        self.name = name
        self.filters: tuple[CanFilter, ...] | None = None
        self.queue: deque[CanFrame] = deque()

    def accepts(self, frame: CanFrame) -> bool:
        f = self.filters
        return f is None or any(x.matches(frame) for x in f)

    def send(self, frame: CanFrame) -> None:
        """Queue ``frame`` on the shared bus timeline."""
        self.hub.transmit(frame)

    def receive(self, timeout_s: float) -> CanFrame | None:
        """Next delivered frame (never waits: the bench loop waits for the socket)."""
        return self.queue.popleft() if self.queue else None

    def set_filters(self, filters: Sequence[CanFilter] | None) -> None:
        """Acceptance filters of this node."""
        self.filters = None if filters is None else tuple(filters)

    def close(self) -> None:
        """Nothing to release (the hub owns the socket)."""


class CanHub:
    """The bench's socket on one CAN channel, paced at the bit rate (see module doc).

    ``bus``: a ``hal.transport.CanBus`` (``drivers.transports.PythonCanBus``);
    ``bitrate`` / ``data_bitrate`` (bit/s), ``fd``; ``window_s``: bus-load window.
    """

    def __init__(
        self,
        bus: CanBus,
        bitrate: int,
        clock: Callable[[], float],
        *,
        fd: bool = False,
        data_bitrate: int | None = None,
        window_s: float = 0.1,
    ) -> None:
        self.bus = bus
        self.bitrate = bitrate
        self.data_bitrate = data_bitrate
        self.fd = fd
        self.clock = clock
        self.nodes: list[HubNode] = []
        self.free_at = 0.0
        self._rx: deque[tuple[float, CanFrame]] = deque()
        self._tx: deque[tuple[float, CanFrame]] = deque()
        self.t0 = clock()
        self.busy_s = 0.0
        self.frames_to_devices = 0
        self.frames_from_devices = 0
        self.frames_unrouted = 0
        self.window_s = window_s
        self._windows: dict[int, float] = {}  # window index → bus time inside it
        self.max_backlog_s = 0.0

    def node(self, name: str) -> HubNode:
        """A new node view (one per endpoint)."""
        n = HubNode(self, name)
        self.nodes.append(n)
        return n

    def frame_time_s(self, frame: CanFrame) -> float:
        """Bus time of ``frame`` at this hub's rates."""
        return can_frame_time_s(
            len(frame.data),
            self.bitrate,
            fd=frame.is_fd,
            data_bitrate=self.data_bitrate,
            bitrate_switch=frame.bitrate_switch,
            extended_id=frame.is_extended_id,
        )

    def _occupy(self, now: float, frame: CanFrame) -> float:
        dur = self.frame_time_s(frame)
        start = max(now, self.free_at)
        end = start + dur
        self.free_at = end
        self.busy_s += dur
        self.max_backlog_s = max(self.max_backlog_s, end - now)
        w = self.window_s
        k = int((start - self.t0) // w)
        while True:  # the frame's bus time, split over the windows it spans
            w_end = self.t0 + (k + 1) * w
            part = min(end, w_end) - max(start, self.t0 + k * w)
            self._windows[k] = self._windows.get(k, 0.0) + max(part, 0.0)
            if end <= w_end:
                break
            k += 1
        return end

    @property
    def peak_load(self) -> float:
        """Highest bus load over one window."""
        return max(self._windows.values(), default=0.0) / self.window_s

    def transmit(self, frame: CanFrame) -> None:
        """A node's reply: on the wire once the bus has carried it."""
        self._tx.append((self._occupy(self.clock(), frame), frame))
        self.frames_from_devices += 1

    def pump(self, now: float | None = None) -> None:
        """Take frames from the socket, deliver and send what is due."""
        now = self.clock() if now is None else now
        while (frame := self.bus.receive(0.0)) is not None:
            targets = [n for n in self.nodes if n.accepts(frame)]
            if not targets:
                self.frames_unrouted += 1
                continue
            self.frames_to_devices += 1
            self._rx.append((self._occupy(now, frame), frame))
        while self._rx and self._rx[0][0] <= now:
            frame = self._rx.popleft()[1]
            for n in self.nodes:
                if n.accepts(frame):
                    n.queue.append(frame)
        while self._tx and self._tx[0][0] <= now:
            self.bus.send(self._tx.popleft()[1])

    def next_due(self) -> float | None:
        """When the next delivery or send is due (None: idle)."""
        times = [q[0][0] for q in (self._rx, self._tx) if q]
        return min(times) if times else None

    def stats(self, now: float | None = None) -> dict[str, Any]:
        """Frame counts, rates and bus load."""
        now = self.clock() if now is None else now
        elapsed = max(now - self.t0, 1e-9)
        frames = self.frames_to_devices + self.frames_from_devices
        return {
            "bitrate": self.bitrate,
            "data_bitrate": self.data_bitrate,
            "fd": self.fd,
            "elapsed_s": elapsed,
            "frames_to_devices": self.frames_to_devices,
            "frames_from_devices": self.frames_from_devices,
            "frames_unrouted": self.frames_unrouted,
            "frames_per_s": frames / elapsed,
            "bus_load": self.busy_s / elapsed,
            "bus_load_peak": self.peak_load,
            "bus_load_window_s": self.window_s,
            "max_backlog_s": self.max_backlog_s,
        }
