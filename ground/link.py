"""Radio link emulator between the ground and one module, driven by simulated time.

Nothing here sleeps or reads a clock: the caller passes ``t_s`` (simulated seconds) to
:meth:`RadioChannel.send` and :meth:`RadioChannel.poll`, so the SITL steps the link in
lock-step with the plant and a run is reproducible from its seed.

Per direction (:class:`RadioChannel`), for each frame of ``n`` bytes:

* **serialisation**: the transmitter sends one frame at a time; a frame starts at
  ``max(t_send, end of the previous frame)`` and lasts ``n * bits_per_byte /
  bandwidth_bps`` (9600 bit/s and 8 bits per byte by default: 1 ms per byte);
* **latency**: arrival = end of transmission + ``latency_s`` (propagation + modem);
* **outages**: a frame whose transmission overlaps an outage window ``[start, end)`` is
  lost (out of contact);
* **loss**: otherwise lost with probability ``loss_probability``;
* **bit errors**: otherwise each bit is flipped independently with probability
  ``bit_error_rate`` (the number of flips is drawn binomial, the positions uniformly);
  the frame is delivered corrupted and the receiver's CRC must catch it.

Random draws come from a ``numpy.random.Generator`` seeded per channel, taken at send
time in send order, so the outcome depends only on the seed and the sends.
"""

from __future__ import annotations

import hashlib
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator


class LinkConfig(BaseModel):
    """One direction of the UHF link."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    bandwidth_bps: float = Field(default=9600.0, gt=0, description="bit/s on air")
    bits_per_byte: float = Field(default=8.0, ge=8, description="on-air bits per byte (framing)")
    latency_s: float = Field(default=0.0, ge=0, description="after the last bit, s")
    loss_probability: float = Field(default=0.0, ge=0, le=1)
    bit_error_rate: float = Field(default=0.0, ge=0, le=0.5)
    outages: list[tuple[float, float]] = Field(default_factory=list, description="[start, end) s")

    @model_validator(mode="after")
    def _outages_ordered(self) -> LinkConfig:
        for i, (start, end) in enumerate(self.outages):
            if not end > start:
                raise ValueError(f"outages[{i}] = ({start}, {end}): end must be after start")
        return self


@dataclass(frozen=True, slots=True)
class Delivery:
    """A frame that came out of the link: when, what (maybe corrupted), and its id."""

    t_s: float
    frame: bytes
    frame_id: int
    bits_flipped: int


@dataclass(slots=True)
class LinkStats:
    sent: int = 0
    delivered: int = 0
    lost_random: int = 0
    lost_outage: int = 0
    corrupted: int = 0
    bits_flipped: int = 0
    bytes_sent: int = 0
    #: SHA-256 over every frame sent, in order (two runs sent the same bytes iff equal)
    sent_digest: Any = field(default_factory=hashlib.sha256, repr=False, compare=False)

    def as_dict(self) -> dict[str, int | str]:
        out: dict[str, int | str] = {
            k: getattr(self, k) for k in self.__slots__ if k != "sent_digest"
        }
        out["sent_sha256"] = self.sent_digest.hexdigest()
        return out


@dataclass(slots=True)
class RadioChannel:
    """One direction of the link (ground→module uplink or module→ground downlink)."""

    config: LinkConfig = field(default_factory=lambda: LinkConfig())
    seed: int | None = 0
    stats: LinkStats = field(default_factory=LinkStats)
    _rng: np.random.Generator = field(init=False)
    _busy_until_s: float = field(init=False, default=-np.inf)
    _in_flight: deque[Delivery] = field(init=False, default_factory=deque)
    _next_id: int = field(init=False, default=0)
    _last_t_s: float = field(init=False, default=-np.inf)

    def __post_init__(self) -> None:
        self._rng = np.random.default_rng(self.seed)

    def airtime_s(self, n_bytes: int) -> float:
        """Seconds to serialise ``n_bytes`` on air."""
        return n_bytes * self.config.bits_per_byte / self.config.bandwidth_bps

    def in_outage(self, start_s: float, end_s: float | None = None) -> bool:
        """Whether ``[start_s, end_s]`` overlaps an outage window."""
        end_s = start_s if end_s is None else end_s
        return any(start_s < b and end_s >= a for a, b in self.config.outages)

    def send(self, t_s: float, frame: bytes) -> int:
        """Queue ``frame`` for transmission at ``t_s``; returns its frame id."""
        if not np.isfinite(t_s):
            raise ValueError(f"t_s={t_s!r} is not finite")
        if t_s < self._last_t_s:
            raise ValueError(f"t_s={t_s} s is before the previous call at {self._last_t_s} s")
        if not frame:
            raise ValueError("frame is empty")
        self._last_t_s = t_s
        frame_id = self._next_id
        self._next_id += 1
        self.stats.sent += 1
        self.stats.bytes_sent += len(frame)
        self.stats.sent_digest.update(frame)
        start = max(t_s, self._busy_until_s)
        end = start + self.airtime_s(len(frame))
        self._busy_until_s = end
        # draw in a fixed order so outcomes depend only on seed and sends
        u_loss = self._rng.random()
        nbits = 8 * len(frame)
        n_flips = int(self._rng.binomial(nbits, self.config.bit_error_rate))
        if self.in_outage(start, end):
            self.stats.lost_outage += 1
            return frame_id
        if u_loss < self.config.loss_probability:
            self.stats.lost_random += 1
            return frame_id
        data = bytes(frame)
        if n_flips:
            positions = self._rng.choice(nbits, size=n_flips, replace=False)
            buf = np.frombuffer(data, dtype=np.uint8).copy()
            np.bitwise_xor.at(buf, positions // 8, (0x80 >> (positions % 8)).astype(np.uint8))
            data = buf.tobytes()
            self.stats.corrupted += 1
            self.stats.bits_flipped += n_flips
        arrival = end + self.config.latency_s
        self._in_flight.append(Delivery(arrival, data, frame_id, n_flips))
        return frame_id

    def poll(self, t_s: float) -> list[Delivery]:
        """Frames that have arrived by ``t_s``, in arrival order (removed from the link)."""
        if t_s < self._last_t_s:
            raise ValueError(f"t_s={t_s} s is before the previous call at {self._last_t_s} s")
        self._last_t_s = t_s
        q = self._in_flight
        if not q or q[0].t_s > t_s:  # nothing has arrived (``delivered`` += 0)
            return []
        out = []
        while self._in_flight and self._in_flight[0].t_s <= t_s:
            out.append(self._in_flight.popleft())
        self.stats.delivered += len(out)
        return out

    @property
    def in_flight(self) -> int:
        return len(self._in_flight)

    @property
    def busy_until_s(self) -> float:
        return float(self._busy_until_s)


@dataclass(slots=True)
class RadioLink:
    """Both directions between the ground and one module, each with its own RNG stream."""

    module: int
    uplink: RadioChannel
    downlink: RadioChannel

    @classmethod
    def create(
        cls,
        module: int,
        uplink: LinkConfig | None = None,
        downlink: LinkConfig | None = None,
        seed: int = 0,
    ) -> RadioLink:
        """Streams derived from ``seed`` and ``module`` (``SeedSequence`` spawn), so each
        module's link is independent and reproducible."""
        up_seed, down_seed = np.random.SeedSequence([seed, module]).spawn(2)
        return cls(
            module,
            RadioChannel(uplink or LinkConfig(), int(up_seed.generate_state(1)[0])),
            RadioChannel(downlink or LinkConfig(), int(down_seed.generate_state(1)[0])),
        )
