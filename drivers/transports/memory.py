"""In-memory transports: a connected byte-stream pair and a CAN hub with many nodes.

Nothing here sleeps. A read with nothing pending returns at once (``b""`` / ``None``) —
the simulated clock does not move while a driver waits — after giving the other end one
chance to run: each end may have a *service hook* (``set_service``), a callable run
synchronously when data arrives at that end and when the other end polls an empty
input. An in-process emulator attached as the service of its end therefore answers a
request before the driver's read returns, with no threads.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence

from hal.transport import CanFilter, CanFrame, TransportError, make_can_frame

Service = Callable[[], None]


class MemoryByteStream:
    """One end of an in-memory byte pipe (``hal.transport.ByteStream``)."""

    __slots__ = ("_closed", "_in_service", "_peer", "_rx", "_service", "bytes_written")

    def __init__(self) -> None:
        self._rx = bytearray()
        self._peer: MemoryByteStream | None = None
        self._service: Service | None = None
        self._in_service = False
        self._closed = False
        self.bytes_written = 0

    def set_service(self, service: Service | None) -> None:
        """Run ``service()`` when bytes arrive here and when the peer reads an empty input."""
        self._service = service

    def _run_service(self) -> None:
        if self._service is not None and not self._in_service:
            self._in_service = True
            try:
                self._service()
            finally:
                self._in_service = False

    def write(self, data: bytes) -> None:
        """Deliver ``data`` to the peer's input, then run the peer's service hook."""
        if self._closed or self._peer is None or self._peer._closed:
            raise TransportError("in-memory stream is closed or not connected")
        self._peer._rx += data
        self.bytes_written += len(data)
        self._peer._run_service()

    def read(self, max_bytes: int, timeout_s: float = 0.0) -> bytes:
        """Up to ``max_bytes`` pending bytes; never waits (``timeout_s`` is not slept)."""
        if self._closed:
            raise TransportError("in-memory stream is closed")
        if not self._rx and self._peer is not None:
            self._peer._run_service()
        data = bytes(self._rx[:max_bytes])
        del self._rx[:max_bytes]
        return data

    def pending(self) -> int:
        """Bytes waiting to be read at this end."""
        return len(self._rx)

    def flush(self) -> None:
        """Nothing to do: writes are delivered at once."""

    def discard_input(self) -> None:
        """Drop pending input."""
        self._rx.clear()

    def close(self) -> None:
        """Close this end."""
        self._closed = True


def stream_pair() -> tuple[MemoryByteStream, MemoryByteStream]:
    """Two connected ends: what one writes the other reads."""
    a, b = MemoryByteStream(), MemoryByteStream()
    a._peer, b._peer = b, a
    return a, b


class MemoryCanBus:
    """One node on a ``MemoryCanHub`` (``hal.transport.CanBus``), with its own queue."""

    __slots__ = (
        "_closed",
        "_exact_ids",
        "_filters",
        "_hub",
        "_in_service",
        "_queue",
        "_service",
        "name",
        "overruns",
    )

    def __init__(self, hub: MemoryCanHub, name: str, queue_size: int) -> None:
        self._hub = hub
        self.name = name
        self._queue: deque[CanFrame] = deque(maxlen=queue_size)
        self._filters: tuple[CanFilter, ...] | None = None
        self._exact_ids: frozenset[int] | None = None
        self._service: Service | None = None
        self._in_service = False
        self._closed = False
        self.overruns = 0

    def set_service(self, service: Service | None) -> None:
        """Run ``service()`` when a frame is queued here and when another node polls."""
        self._service = service

    def _run_service(self) -> None:
        if self._service is not None and not self._in_service:
            self._in_service = True
            self._hub.servicing += 1
            try:
                self._service()
            finally:
                self._in_service = False
                self._hub.servicing -= 1

    def _accepts(self, frame: CanFrame) -> bool:
        if self._exact_ids is not None:
            return not frame.is_extended_id and frame.arbitration_id in self._exact_ids
        return self._filters is None or any(f.matches(frame) for f in self._filters)

    def _deliver(self, frame: CanFrame) -> bool:
        if self._closed or not self._accepts(frame):
            return False
        if len(self._queue) == self._queue.maxlen:
            self.overruns += 1  # oldest frame lost, like a full controller FIFO
        self._queue.append(frame)
        return True

    def send(self, frame: CanFrame) -> None:
        """Put ``frame`` on the bus: queued at every other node whose filters accept it."""
        if self._closed:
            raise TransportError(f"CAN node {self.name!r} is closed")
        limit = 64 if frame.is_fd else 8
        if len(frame.data) > limit:
            raise ValueError(
                f"CAN frame data length {len(frame.data)} exceeds {limit} "
                f"({'FD' if frame.is_fd else 'classic'} frame)"
            )
        self._hub.broadcast(self, frame)

    def receive(self, timeout_s: float = 0.0) -> CanFrame | None:
        """Next queued frame, or None at once (``timeout_s`` is not slept)."""
        if self._closed:
            raise TransportError(f"CAN node {self.name!r} is closed")
        if not self._queue:
            self._hub.poll_others(self)
        return self._queue.popleft() if self._queue else None

    def set_filters(self, filters: Sequence[CanFilter] | None) -> None:
        """Acceptance filters (None: accept all)."""
        self._filters = None if filters is None else tuple(filters)
        # fast path: every filter names one standard identifier exactly
        exact = self._filters is not None and all(
            f.can_mask == 0x7FF and f.extended is False for f in self._filters
        )
        self._exact_ids = frozenset(f.can_id for f in self._filters or ()) if exact else None
        self._hub.reindex()

    def close(self) -> None:
        """Leave the hub."""
        self._closed = True
        self._hub.detach(self)


class MemoryCanHub:
    """An in-memory CAN bus: every frame sent by one node reaches all the others.

    ``clock``: optional callable giving the receive timestamp (seconds) of each frame.
    """

    def __init__(self, clock: Callable[[], float] | None = None) -> None:
        self._nodes: list[MemoryCanBus] = []
        self._by_id: dict[int, list[MemoryCanBus]] = {}
        self._general: list[MemoryCanBus] = []
        self._clock = clock
        self.frames_sent = 0
        self.servicing = 0  # services running now (a service's own reads do not poll)

    def node(self, name: str = "", queue_size: int = 256) -> MemoryCanBus:
        """A new node on this bus."""
        bus = MemoryCanBus(self, name or f"node{len(self._nodes)}", queue_size)
        self._nodes.append(bus)
        self.reindex()
        return bus

    def reindex(self) -> None:
        """Rebuild the delivery index (nodes with exact-id filters by id, the rest apart)."""
        self._by_id = {}
        self._general = []
        for n in self._nodes:
            if n._exact_ids is None:
                self._general.append(n)
            else:
                for i in n._exact_ids:
                    self._by_id.setdefault(i, []).append(n)

    def detach(self, node: MemoryCanBus) -> None:
        """Remove ``node`` (called by ``MemoryCanBus.close``)."""
        if node in self._nodes:
            self._nodes.remove(node)
            self.reindex()

    def broadcast(self, sender: MemoryCanBus, frame: CanFrame) -> None:
        """Deliver ``frame`` from ``sender`` to every other node, then run their services."""
        self.frames_sent += 1
        if self._clock is not None:
            frame = make_can_frame(
                frame.arbitration_id,
                frame.data,
                frame.is_extended_id,
                frame.is_fd,
                frame.bitrate_switch,
                self._clock(),
            )
        exact = None if frame.is_extended_id else self._by_id.get(frame.arbitration_id)
        general = self._general
        if exact is None:
            candidates = general
        elif general:
            candidates = general + exact
        else:
            # the usual case: only nodes whose exact-id filters name this identifier, so
            # their filters accept it without looking (``_accepts``); typically one node
            if len(exact) == 1:
                node = exact[0]
                if node is not sender and not node._closed:
                    queue = node._queue
                    if len(queue) == queue.maxlen:
                        node.overruns += 1  # oldest frame lost, like a full controller FIFO
                    queue.append(frame)
                    if node._service is not None:
                        node._run_service()
                return
            candidates = exact
        receivers = [n for n in candidates if n is not sender and n._deliver(frame)]
        for node in receivers:
            node._run_service()

    def poll_others(self, poller: MemoryCanBus) -> None:
        """Give every node but ``poller`` a chance to run (delayed replies, etc.); not
        from inside a service (no recursion between emulators)."""
        if self.servicing:
            return
        for node in list(self._nodes):
            if node is not poller:
                node._run_service()
