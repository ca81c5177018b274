"""A crosslink attacker on the UHF channel (the ``crosslink-impostor`` and
``crosslink-replay`` faults of ``sim.sitl.config``).

The attacker listens to the channel like any receiver: it keeps every genuine crosslink
heartbeat (TM[3,25] with ``CROSSLINK_SID``) each module transmits. At the fault's time it
transmits to every live module:

* ``crosslink-impostor``: for every module, a heartbeat in that module's name built from
  its last genuine one — proposing the next mission phase and claiming a crosslink
  sequence number far above the genuine one — tagged with a key the attacker made up (it
  has no swarm key); a module that took it would count that peer as ready;
* ``crosslink-replay``: every genuine heartbeat heard so far, re-sent as recorded (valid
  tags, old sequence numbers).

What was sent is counted (:attr:`CrosslinkAttacker.sent`); what the modules rejected is
their swarm app's ``XL_REJECTED`` count, reported by the runner's summary.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

from drivers.ccsds import pus
from drivers.ccsds.errors import DecodeError
from drivers.ccsds.packets import TM_SOURCE_DATA_OFFSET, parse_tm, peek_tm
from drivers.ccsds.source import TelemetrySource
from drivers.packet_link import CROSSLINK_SID
from fsw.apps.swarm import CrosslinkSecurity

ATTACK_KINDS = ("crosslink-impostor", "crosslink-replay")
#: the impostor's made-up key (it does not know the swarm key)
IMPOSTOR_KEY = hashlib.sha256(b"bolas-sitl-impostor").digest()
#: a claimed crosslink sequence this far above the genuine one
SEQ_JUMP = 1 << 40


def is_crosslink(packet: bytes) -> bool:
    """Whether ``packet`` claims to be a crosslink heartbeat (header bytes only)."""
    head = peek_tm(packet)
    return (
        head is not None
        and head[1:] == (3, pus.HK_REPORT)
        and len(packet) > TM_SOURCE_DATA_OFFSET + 2
        and int.from_bytes(packet[TM_SOURCE_DATA_OFFSET : TM_SOURCE_DATA_OFFSET + 2], "big")
        == CROSSLINK_SID
    )


@dataclass
class CrosslinkAttacker:
    """Records the channel's heartbeats; forges or replays them on demand."""

    heard: list[tuple[int, bytes]] = field(default_factory=list)
    sent: dict[str, int] = field(default_factory=lambda: dict.fromkeys(ATTACK_KINDS, 0))

    def listen(self, module: int, packet: bytes) -> None:
        """One packet module ``module`` put on the air (kept if it is a heartbeat)."""
        if is_crosslink(packet):
            self.heard.append((module, packet))

    def frames(self, kind: str, t_s: float) -> list[bytes]:
        """The packets of attack ``kind`` at scene time ``t_s`` (counted as sent)."""
        if kind == "crosslink-replay":
            out = [p for _, p in self.heard]
        else:
            last = {m: p for m, p in self.heard}
            out = [f for m, p in sorted(last.items()) if (f := forge(m, p, t_s)) is not None]
        self.sent[kind] += len(out)
        return out


def forge(module: int, genuine: bytes, t_s: float, key: bytes = IMPOSTOR_KEY) -> bytes | None:
    """A heartbeat in ``module``'s name from its genuine ``genuine``: the next phase
    proposed, the crosslink sequence jumped, tagged under ``key`` (the attacker's own:
    :data:`IMPOSTOR_KEY`; None if ``genuine`` is no heartbeat)."""
    try:
        report = pus.decode_tm_payload(parse_tm(genuine))
    except DecodeError:
        return None
    if not isinstance(report, pus.HousekeepingReport) or len(report.samples) < 5:
        return None
    samples = [list(s) for s in report.samples]  # content fields, then sequence and tag
    phase = int(samples[0][2])
    samples[1][2] = min(phase + 1, 254)  # "ready for the next phase"
    samples[-2][2] = int(samples[-2][2]) + SEQ_JUMP
    content = tuple(int(x[2]) for x in samples[:-2])
    samples[-1][2] = CrosslinkSecurity(key).tag(module, int(samples[-2][2]), content)
    return TelemetrySource(module).housekeeping(
        t_s, [(int(c), str(w), v) for c, w, v in samples], CROSSLINK_SID
    )
