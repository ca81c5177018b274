"""Request/response engines shared by the drivers: retries, timeouts, link health.

Policy (``LinkPolicy``), the documented behaviour of every driver:

- an exchange sends the request and waits for the matching reply (same sequence number
  on serial, same ``Counter`` and node on CAN); each wait is one transport read with
  ``timeout_s`` (an in-memory transport answers at once or not at all: no sleeping);
- a reply to an earlier request is dropped (``stale_replies``); a frame that fails its
  CRC or does not decode is dropped (``corrupt_frames``, ``garbage_bytes``) and the wait
  goes on; at most ``max_reads`` reads in a row without a reply of ours, so a babbling line
  cannot hang it while a slow line that keeps delivering (a long transfer at 115200 baud,
  a few bytes per read) is not cut off;
- no matching reply: retry, up to ``retries`` more attempts (``retries``, ``timeouts``).
  A retry is a retransmission: the same bytes with the same sequence number / ``Counter``,
  so a device that got the request but whose reply was lost answers again without acting
  twice (at-most-once: the device side resends its last replies for a byte-identical
  repeat of its last request, ``sim.devices.endpoints``) — a retried FIRE fires once;
  then the exchange fails with ``Fault.TIMEOUT`` (``Fault.CORRUPT`` when only corrupt
  frames came back) — a value, never an exception;
- after ``not_responding_after`` consecutive failed exchanges the link is
  ``LinkState.NOT_RESPONDING`` and exchanges make a single attempt (no retries, to spare
  the bus) until a reply arrives, which restores ``LinkState.OK``;
- a transport error (port gone) fails the exchange with ``Fault.TRANSPORT``.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from drivers.can.codec import CanCodec, DecodedFrame, default_codec
from drivers.framing import StreamDecoder, encode_frame
from hal.health import DeviceHealth, Fault, LinkState
from hal.transport import ByteStream, CanBus, TransportError

Clock = Callable[[], float]


@dataclass(frozen=True, slots=True)
class LinkPolicy:
    """Retry and timeout policy of one link (see module docstring)."""

    timeout_s: float = 0.05
    retries: int = 2
    not_responding_after: int = 3
    max_reads: int = 64

    def __post_init__(self) -> None:
        if not self.timeout_s >= 0.0:
            raise ValueError(f"timeout_s {self.timeout_s} must be >= 0")
        if self.retries < 0:
            raise ValueError(f"retries {self.retries} must be >= 0")
        if self.not_responding_after < 1:
            raise ValueError(f"not_responding_after {self.not_responding_after} must be >= 1")
        if self.max_reads < 1:
            raise ValueError(f"max_reads {self.max_reads} must be >= 1")


class HealthTracker:
    """Keeps a ``DeviceHealth`` up to date from the outcomes of exchanges."""

    __slots__ = ("clock", "health", "policy")

    def __init__(self, clock: Clock, policy: LinkPolicy) -> None:
        self.clock = clock
        self.policy = policy
        self.health = DeviceHealth()

    @property
    def attempts(self) -> int:
        """Attempts the next exchange may make."""
        if self.health.state is LinkState.NOT_RESPONDING:
            return 1
        return 1 + self.policy.retries

    def succeeded(self) -> float:
        """Record a good reply; returns its time."""
        h = self.health
        t = self.clock()
        h.replies += 1
        h.consecutive_failures = 0
        h.state = LinkState.OK
        h.last_reply_t_s = t
        return t

    def failed(self, fault: Fault) -> float:
        """Record a failed exchange; returns the time."""
        h = self.health
        h.last_fault = fault
        h.consecutive_failures += 1
        if h.consecutive_failures >= self.policy.not_responding_after:
            h.state = LinkState.NOT_RESPONDING
        else:
            h.state = LinkState.DEGRADED
        return self.clock()

    def flag(self, fault: Fault) -> None:
        """Record a reply that arrived but was bad (out of range, device error)."""
        h = self.health
        h.last_fault = fault
        if fault is Fault.OUT_OF_RANGE:
            h.out_of_range += 1
        elif fault is Fault.DEVICE_ERROR:
            h.device_errors += 1


@dataclass(frozen=True, slots=True)
class SerialReply:
    """One reply payload on a COBS link: message ``kind``, ``seq``, ``body``."""

    kind: int
    seq: int
    body: bytes


class SerialLink:
    """Request/response over a ``ByteStream`` with COBS + length + CRC-32C framing.

    Payload layout (both directions): ``kind`` (1 byte), ``seq`` (1 byte), body. A
    reply carries the ``seq`` of its request.
    """

    def __init__(self, stream: ByteStream, clock: Clock, policy: LinkPolicy | None = None):
        self.stream = stream
        self.tracker = HealthTracker(clock, policy or LinkPolicy())
        self.decoder = StreamDecoder()
        self._seq = 0
        self._pending: deque[SerialReply] = deque()
        self._counted = (0, 0)

    @property
    def health(self) -> DeviceHealth:
        """Link health."""
        return self.tracker.health

    def _sync_counters(self) -> None:
        s = self.decoder.stats
        dropped, garbage = s.dropped, s.garbage_bytes
        self.health.corrupt_frames += dropped - self._counted[0]
        self.health.garbage_bytes += garbage - self._counted[1]
        self._counted = (dropped, garbage)

    def _fill(self) -> bool:
        """One transport read into the pending queue; False on a timeout (nothing read)."""
        data = self.stream.read(4096, self.tracker.policy.timeout_s)
        if not data:
            return False
        for payload in self.decoder.feed(data):
            if len(payload) >= 2:
                self._pending.append(SerialReply(payload[0], payload[1], payload[2:]))
            else:
                self.decoder.stats.framing_errors += 1
        self._sync_counters()
        return True

    def send(self, kind: int, body: bytes = b"", seq: int | None = None) -> int:
        """Send one request; returns its sequence number (``seq`` given: a retransmission
        of that request, same number)."""
        if seq is None:
            seq = self._seq = (self._seq + 1) & 0xFF
        self.stream.write(encode_frame(bytes([kind, seq]) + body))
        self.health.requests += 1
        return seq

    def collect(
        self,
        seq: int,
        done: Callable[[list[SerialReply]], bool],
        max_reads: int | None = None,
    ) -> list[SerialReply]:
        """Replies with ``seq`` until ``done(replies)``, a read times out, or ``max_reads``
        reads in a row (default: the policy's) bring no reply with ``seq``."""
        got: list[SerialReply] = []
        limit = max_reads or self.tracker.policy.max_reads
        reads_left = limit
        while True:
            while self._pending:
                r = self._pending.popleft()
                if r.seq == seq:
                    got.append(r)
                    reads_left = limit  # progress: the budget guards idle reads only
                    if done(got):
                        return got
                else:
                    self.health.stale_replies += 1
            if reads_left == 0 or not self._fill():
                return got
            reads_left -= 1

    def exchange(
        self,
        kind: int,
        body: bytes,
        accept: Callable[[SerialReply], bool],
    ) -> SerialReply | Fault:
        """Send and wait for one reply that ``accept`` takes, with the retry policy.

        Returns the reply (health updated as a success) or the ``Fault`` (health updated
        as a failure).
        """
        corrupt_before = self.health.corrupt_frames
        seq: int | None = None
        for attempt in range(self.tracker.attempts):
            if attempt:
                self.health.retries += 1
            try:
                seq = self.send(kind, body, seq)
                replies = self.collect(seq, lambda rs: accept(rs[-1]))
            except TransportError:
                self.tracker.failed(Fault.TRANSPORT)
                return Fault.TRANSPORT
            if replies and accept(replies[-1]):
                self.tracker.succeeded()
                return replies[-1]
            self.health.timeouts += 1
        fault = Fault.CORRUPT if self.health.corrupt_frames > corrupt_before else Fault.TIMEOUT
        self.tracker.failed(fault)
        return fault


class CanLink:
    """Request/response with one CAN device node, messages from the DBC.

    ``configure_filters``: set the bus's acceptance filters to this device's reply
    messages (do so when the driver owns its bus object, e.g. one python-can socket or
    one ``MemoryCanHub`` node per driver; pass False when several drivers share one).
    """

    def __init__(
        self,
        bus: CanBus,
        node: int,
        clock: Clock,
        policy: LinkPolicy | None = None,
        replies: tuple[str, ...] = (),
        codec: CanCodec | None = None,
        configure_filters: bool = True,
    ) -> None:
        self.bus = bus
        self.node = node
        self.codec = codec or default_codec()
        self.tracker = HealthTracker(clock, policy or LinkPolicy())
        self._counter = 0
        if not 0 <= node <= 15:
            raise ValueError(f"CAN node {node} outside 0..15")
        if configure_filters and replies:
            bus.set_filters([self.codec.filter_for(name, node) for name in replies])

    @property
    def health(self) -> DeviceHealth:
        """Link health."""
        return self.tracker.health

    def exchange(
        self, request: str, signals: Mapping[str, float], reply: str
    ) -> DecodedFrame | Fault:
        """Send ``request`` (its ``Counter`` set here) and wait for ``reply`` echoing it."""
        health, tracker, codec, bus, node = (
            self.health,
            self.tracker,
            self.codec,
            self.bus,
            self.node,
        )
        corrupt_before = health.corrupt_frames
        policy = tracker.policy
        timeout_s, max_reads = policy.timeout_s, policy.max_reads
        counter = self._counter = (self._counter + 1) & 0xF
        frame = codec.encode(request, node, {**signals, "Counter": counter})
        for attempt in range(tracker.attempts):
            if attempt:
                health.retries += 1  # a retransmission: same frame, same Counter
            try:
                bus.send(frame)
                health.requests += 1
                for _ in range(max_reads):
                    got = bus.receive(timeout_s)
                    if got is None:
                        break
                    try:
                        decoded = codec.decode(got)
                    except ValueError:
                        health.corrupt_frames += 1
                        continue
                    if decoded.name != reply or decoded.node != node:
                        continue  # other traffic on the bus
                    if decoded.signals["Counter"] != counter:
                        health.stale_replies += 1
                        continue
                    tracker.succeeded()
                    return decoded
            except TransportError:
                tracker.failed(Fault.TRANSPORT)
                return Fault.TRANSPORT
            health.timeouts += 1
        fault = Fault.CORRUPT if health.corrupt_frames > corrupt_before else Fault.TIMEOUT
        tracker.failed(fault)
        return fault
