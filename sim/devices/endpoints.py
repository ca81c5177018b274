"""Device-side transports: decode requests, let the emulator answer, apply faults, send.

Three endpoints, one per wire format, all reusing ``drivers``' encoders so both ends of
every wire share one definition:

- ``CobsEndpoint``: COBS + length + CRC-32C frames (vision board);
- ``KissEndpoint``: KISS + SMACK frames (UHF radio), also pushes unsolicited packets;
- ``CanEndpoint``: DBC messages of one device node.

``service()`` does all pending work and returns; nothing sleeps. In process, attach it
as the service hook of the device's end of an in-memory transport
(``endpoint.attach()``) and the driver's request is answered before its read returns.
On a real port (pty, ``loop://`` bench, python-can ``virtual``), run ``serve_forever`` on a
thread. Delayed replies (``FaultConfig.delay_s``) wait in a queue until the endpoint's
clock (default: the emulator's plant time) reaches their release time.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable
from typing import Any, Protocol, Self

from drivers import kiss
from drivers.can.codec import CanCodec, default_codec
from drivers.framing import StreamDecoder, encode_frame
from hal.transport import ByteStream, CanBus, CanFrame
from sim.devices.faults import FaultConfig, FaultInjector


class StreamDevice(Protocol):
    """An emulator answering COBS requests."""

    def advance(self) -> None:
        """Bring the device model up to plant time."""
        ...

    def handle(self, kind: int, body: bytes) -> list[tuple[int, bytes]]:
        """Replies ``(kind, body)`` to one request."""
        ...


class CanDevice(Protocol):
    """An emulator answering CAN requests."""

    node: int
    REQUESTS: tuple[str, ...]

    def advance(self) -> None:
        """Bring the device model up to plant time."""
        ...

    def handle(self, name: str, signals: dict[str, float]) -> list[tuple[str, dict[str, Any]]]:
        """Replies ``(message name, signals)`` to one request (Counter added by the
        endpoint)."""
        ...


class _Endpoint:
    """Fault application and the delayed-reply queue."""

    def __init__(self, faults: FaultConfig | None, clock: Callable[[], float]) -> None:
        self.faults = FaultInjector(faults)
        self.clock = clock
        self._delayed: deque[tuple[float, Any]] = deque()
        self.requests = 0
        self.bad_requests = 0
        self.replies_sent = 0
        #: byte-identical repeats of the last request (host retransmissions): answered
        #: again with the cached replies, not acted on twice (at-most-once, drivers.link)
        self.repeated_requests = 0
        self._last_request: Any = None
        self._last_replies: list[Any] = []

    def _repeat(self, request: Any, send: Callable[[Any], None]) -> bool:
        """True (and the last replies sent again) if ``request`` repeats the last one."""
        if request != self._last_request:
            return False
        self.repeated_requests += 1
        for reply in self._last_replies:
            self._emit(reply, send)
        return True

    def _emit(self, item: Any, send: Callable[[Any], None]) -> None:
        delay = self.faults.config.delay_s
        if delay > 0.0:
            self._delayed.append((self.clock() + delay, item))
        else:
            send(item)
            self.replies_sent += 1

    def _release(self, send: Callable[[Any], None]) -> None:
        now = self.clock()
        while self._delayed and self._delayed[0][0] <= now:
            send(self._delayed.popleft()[1])
            self.replies_sent += 1

    def service(self, timeout_s: float = 0.0) -> None:
        """Do all pending work (subclasses)."""
        raise NotImplementedError

    def serve_forever(self, stop: threading.Event, poll_s: float = 0.005) -> None:
        """Service until ``stop`` is set (for a thread on a real port)."""
        while not stop.is_set():
            self.service(poll_s)


class _StreamEndpoint(_Endpoint):
    """Device side of a byte-stream link: the stream, the device, fault-filtered writes."""

    def __init__(
        self,
        stream: ByteStream,
        device: Any,
        faults: FaultConfig | None,
        clock: Callable[[], float] | None,
    ) -> None:
        super().__init__(faults, clock or _plant_clock(device))
        self.stream = stream
        self.device = device
        if hasattr(device, "telemetry_filter"):
            device.telemetry_filter = self.faults.telemetry

    def attach(self) -> Self:
        """Make this the service hook of an in-memory ``stream``."""
        self.stream.set_service(self.service)  # type: ignore[attr-defined]
        return self

    def _write(self, data: bytes) -> None:
        out = self.faults.outgoing(data)
        if out is not None:
            self.stream.write(out)


class CobsEndpoint(_StreamEndpoint):
    """Device side of a COBS link on ``stream``."""

    def __init__(
        self,
        stream: ByteStream,
        device: StreamDevice,
        faults: FaultConfig | None = None,
        clock: Callable[[], float] | None = None,
    ) -> None:
        super().__init__(stream, device, faults, clock)
        self.decoder = StreamDecoder()

    def service(self, timeout_s: float = 0.0) -> None:
        """Answer every complete request waiting on the stream."""
        if self._delayed:
            self._release(self._write)
        data = self.stream.read(65536, timeout_s)
        if not data or self.faults.dead:
            return
        for payload in self.decoder.feed(data):
            if len(payload) < 2:
                self.bad_requests += 1
                continue
            self.requests += 1
            if self._repeat(payload, self._write):
                continue
            kind, seq, body = payload[0], payload[1], payload[2:]
            self.device.advance()
            replies = [
                encode_frame(bytes([rkind, seq]) + rbody)
                for rkind, rbody in self.device.handle(kind, body)
            ]
            self._last_request, self._last_replies = payload, replies
            for reply in replies:
                self._emit(reply, self._write)


class KissDevice(Protocol):
    """An emulator behind a KISS link (the radio)."""

    def advance(self) -> None:
        """Bring the device model up to plant time."""
        ...

    def handle_frame(self, frame: kiss.KissFrame) -> list[tuple[int, bytes]]:
        """Replies ``(kiss command, data)`` to one host frame."""
        ...

    def take_unsolicited(self) -> list[tuple[int, bytes]]:
        """Frames the device sends on its own (received packets)."""
        ...


class KissEndpoint(_StreamEndpoint):
    """Device side of a KISS + SMACK link on ``stream``."""

    def __init__(
        self,
        stream: ByteStream,
        device: KissDevice,
        faults: FaultConfig | None = None,
        clock: Callable[[], float] | None = None,
    ) -> None:
        super().__init__(stream, device, faults, clock)
        self.decoder = kiss.KissDecoder(require_crc=True)

    def service(self, timeout_s: float = 0.0) -> None:
        """Handle host frames, then push what the device sends on its own."""
        if self._delayed:
            self._release(self._write)
        data = self.stream.read(65536, timeout_s)
        if self.faults.dead:
            return
        self.device.advance()
        for frame in self.decoder.feed(data) if data else []:
            self.requests += 1
            for cmd, out in self.device.handle_frame(frame):
                self._emit(kiss.encode(out, cmd, crc=True), self._write)
        for cmd, out in self.device.take_unsolicited():
            self._emit(kiss.encode(out, cmd, crc=True), self._write)


class CanEndpoint(_Endpoint):
    """Device side of one CAN node: answers the emulator's ``REQUESTS`` for its node.

    ``configure_filters``: accept only those requests on ``bus`` (do so when the endpoint
    owns its bus object).
    """

    def __init__(
        self,
        bus: CanBus,
        device: CanDevice,
        faults: FaultConfig | None = None,
        clock: Callable[[], float] | None = None,
        codec: CanCodec | None = None,
        configure_filters: bool = True,
    ) -> None:
        super().__init__(faults, clock or _plant_clock(device))
        self.bus = bus
        self.device = device
        self.codec = codec or default_codec()
        if configure_filters:
            bus.set_filters([self.codec.filter_for(n, device.node) for n in device.REQUESTS])

    def attach(self) -> CanEndpoint:
        """Make this the service hook of an in-memory CAN node."""
        self.bus.set_service(self.service)  # type: ignore[attr-defined]
        return self

    def _send(self, frame: CanFrame) -> None:
        data = frame.data
        cfg = self.faults.config
        if not (cfg.drop_probability or cfg.corrupt_probability or cfg.garbage_probability):
            self.bus.send(frame)  # no reply fault configured: outgoing() would return data
            return
        out = self.faults.outgoing(data)
        if out is data:  # untouched (the usual case): send the frame as it is
            self.bus.send(frame)
        elif out is not None:
            self.bus.send(CanFrame(frame.arbitration_id, out[-len(data) :], False, frame.is_fd))

    def service(self, timeout_s: float = 0.0) -> None:
        """Answer every request queued on the bus."""
        if self._delayed:
            self._release(self._send)
        bus, device, codec, faults = self.bus, self.device, self.codec, self.faults
        node, requests = device.node, device.REQUESTS
        wait = timeout_s
        while (frame := bus.receive(wait)) is not None:
            wait = 0.0
            if faults.config.dead:
                continue
            try:
                decoded = codec.decode(frame)
            except ValueError:
                self.bad_requests += 1
                continue
            if decoded.node != node or decoded.name not in requests:
                continue
            self.requests += 1
            key = (frame.arbitration_id, bytes(frame.data))
            if self._repeat(key, self._send):
                continue
            device.advance()
            counter = int(decoded.signals["Counter"])
            cfg = faults.config
            replies = []
            for name, signals in device.handle(decoded.name, decoded.signals):
                if cfg.stuck or cfg.noise:
                    signals = faults.telemetry(signals)
                replies.append(
                    codec.encode(name, node, {**signals, "Counter": counter}, strict=False)
                )
            self._last_request, self._last_replies = key, replies
            for reply in replies:
                if cfg.delay_s > 0.0:
                    self._emit(reply, self._send)
                else:
                    self._send(reply)
                    self.replies_sent += 1


def _plant_clock(device: Any) -> Callable[[], float]:
    plant = getattr(device, "plant", None)
    if plant is None:
        raise ValueError("device has no plant: pass clock= to the endpoint")
    clock: Callable[[], float] = plant.t_s
    return clock


class BackgroundServer:
    """Run endpoints on a thread (bench: real ports, python-can virtual); a context manager.

    ``with BackgroundServer(endpoint_a, endpoint_b): ...`` services them every ``poll_s``
    until the block ends. Each endpoint's read waits up to ``poll_s``, so an idle server
    blocks in the transport instead of spinning.
    """

    def __init__(self, *endpoints: _Endpoint, poll_s: float = 0.002) -> None:
        self.endpoints = endpoints
        self.poll_s = poll_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self.error: BaseException | None = None

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                for e in self.endpoints:
                    e.service(self.poll_s / len(self.endpoints))
        except BaseException as error:  # reported by __exit__
            self.error = error

    def __enter__(self) -> BackgroundServer:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        if self.error is not None:
            raise RuntimeError(f"device server failed: {self.error!r}") from self.error
