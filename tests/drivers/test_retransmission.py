"""Retries are retransmissions (drivers/link.py): at-most-once actions, no cut-off slow lines.

References: the link policy in ``drivers/link.py`` — a retry resends the same bytes with
the same sequence number / Counter, and the device side (``sim.devices.endpoints``)
answers a byte-identical repeat of its last request from its cache instead of acting
again. Found by the HIL bench: a lost reply to FIRE used to make the chip fire twice.
"""

from __future__ import annotations

from drivers.framing import encode_frame
from drivers.link import LinkPolicy, SerialLink
from sim.devices.faults import FaultConfig
from sim.devices.plant import StandalonePlant
from sim.devices.rig import InMemoryRig


def test_a_fire_whose_reply_is_lost_fires_once() -> None:
    rig = InMemoryRig(StandalonePlant(), faults={"nozzle": FaultConfig(drop_probability=0.5)})
    fired: list[int] = []
    model = rig.nozzle.model
    real_fire = model.fire
    model.fire = lambda t, mask, pulse: (fired.append(mask), real_fire(t, mask, pulse))[1]
    nozzle = rig.drivers().nozzle
    n = 40
    for _ in range(n):
        nozzle.fire(0b1111, 0.001)
    endpoint = rig.can_endpoints["nozzle"]
    assert nozzle.health.retries > 0  # the faults really cost replies
    assert len(fired) == n  # one action per command, however many retransmissions
    assert endpoint.repeated_requests == nozzle.health.retries


class _SlowStream:
    """A line that carries ``chunk`` bytes per read (a slow UART seen by fast polling)."""

    def __init__(self, data: bytes, chunk: int) -> None:
        self.data, self.chunk = data, chunk

    def write(self, data: bytes) -> None:
        pass

    def read(self, max_bytes: int, timeout_s: float) -> bytes:
        out, self.data = self.data[: self.chunk], self.data[self.chunk :]
        return out

    def flush(self) -> None:
        pass


def test_a_slow_line_that_keeps_delivering_is_not_cut_off() -> None:
    """200 replies of 40 bytes arriving 3 bytes per read take ~2900 reads, far above
    ``max_reads`` = 64; each reply is progress, so all arrive."""
    replies = b"".join(encode_frame(bytes([7, 5]) + bytes(range(38))) for _ in range(200))
    link = SerialLink(_SlowStream(replies, 3), clock=lambda: 0.0, policy=LinkPolicy())
    got = link.collect(5, lambda rs: len(rs) == 200)
    assert len(got) == 200


def test_a_babbling_line_still_ends_the_wait() -> None:
    """Endless garbage (no frame of ours): the wait ends after ``max_reads`` reads."""
    policy = LinkPolicy(max_reads=16)
    link = SerialLink(_SlowStream(b"\x55" * 10_000_000, 7), clock=lambda: 0.0, policy=policy)
    assert link.collect(5, lambda rs: False) == []
    assert link.health.garbage_bytes <= 17 * 7
