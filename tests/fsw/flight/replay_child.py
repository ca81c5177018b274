"""One boot of a flight module on persistent link state, as its own process (tests only).

``python -m tests.fsw.flight.replay_child STATE OUT.json [TRAFFIC.json]``: builds module 1
(in-memory rig, ``keys.state_file = STATE``) and runs 40 frames of 20 ms. Without
``TRAFFIC`` it plays the ground of a pass: resynchronise (with the nonce the module
reports), ``disposal.ARM``, the TC[8,200] arm of ``disposal.INFLATE`` and ``INFLATE``,
and writes the packets it sent to ``TRAFFIC``'s place in ``OUT`` (``"traffic"``). With
``TRAFFIC`` it replays those packets. ``OUT`` holds what the module did: commands
executed, rejections by reason, whether the valve opened, the link's lock state.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from drivers.ccsds import pus
from drivers.ccsds.packets import build_tc, module_apid
from fsw.apps.comms import link_opcodes
from fsw.flight import FlightConfig, build_module, memory_transports
from fsw.flight.config import KeysConfig
from sim.devices.plant import StandalonePlant
from sim.devices.rig import InMemoryRig

KEY = bytes(range(32))


def tc(seq: int, subtype: int, payload: bytes) -> bytes:
    return build_tc(module_apid(1), seq, 8, subtype, payload, key=KEY, spi=1, sequence_number=seq)


def main(state: str, out: str, traffic: str | None) -> None:
    plant = StandalonePlant()
    rig = InMemoryRig(plant)
    config = FlightConfig.for_module(1).model_copy(update={"keys": KeysConfig(state_file=state)})
    m = build_module(config, memory_transports(rig), key=KEY)
    table = {n: o for o, n, _ in m.core.dispatcher.table()}
    sent: list[str] = []
    if traffic is not None:
        recorded = json.loads(Path(traffic).read_text())
        plan = {10 + 3 * i: bytes.fromhex(h) for i, h in enumerate(recorded)}
    else:
        nonce = m.link.acceptor.resync_nonce if m.link is not None else None
        inflate = table["disposal.INFLATE"]
        packets = [
            tc(100, 1, pus.encode_function(link_opcodes()[0], [("i64", nonce)])),
            tc(101, 1, pus.encode_function(table["disposal.ARM"], [])),
            tc(102, pus.ARM_FUNCTION, pus.encode_arm(inflate, [])),
            tc(103, 1, pus.encode_function(inflate, [])),
        ]
        plan = {10 + 3 * i: p for i, p in enumerate(packets)}
        sent = [p.hex() for p in packets]
    for k in range(40):
        if k in plan:
            rig.radio.deliver(plan[k], -80.0)
        m.step()
        rig.prepare(0.02)
        plant.advance(0.02)
        rig.advance()
    comms = m.apps["comms"]
    result = {
        "executed": comms.executed,  # type: ignore[attr-defined]
        "rejections": dict(comms.rejections),  # type: ignore[attr-defined]
        "inflated": m.apps["disposal"].inflated,  # type: ignore[attr-defined]
        "locked": m.link.acceptor.locked if m.link is not None else None,
        "events": m.core.events.names(),
        "traffic": sent,
    }
    Path(out).write_text(json.dumps(result))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3] if len(sys.argv) > 3 else None)
