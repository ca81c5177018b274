"""10,000 junk telecommands through the real radio driver, acceptor and comms: the
rejection downlink stays within its stated budget and no other event is lost."""

from __future__ import annotations

import pytest

from drivers.ccsds import pus
from drivers.ccsds.packets import build_tc, module_apid, parse_tm
from drivers.packet_link import LinkSecurity
from fsw.apps.comms import SECURITY_EVENTS
from fsw.flight import FlightConfig, build_module, memory_transports
from sim.devices.plant import StandalonePlant
from sim.devices.rig import InMemoryRig

KEY = bytes(range(32))
FORGER = bytes(range(64, 96))


@pytest.mark.slow
def test_ten_thousand_junk_tcs_stay_within_budget_and_lose_no_event() -> None:
    plant = StandalonePlant()
    rig = InMemoryRig(plant)
    m = build_module(FlightConfig.for_module(1), memory_transports(rig), key=KEY)
    noop = next(o for o, n, _ in m.core.dispatcher.table() if n == "cmd.NOOP")
    budget = LinkSecurity()
    frames, junk_per_frame = 250, 40  # 5 s of flight time, 10,000 forgeries
    genuine = 0
    for k in range(frames):
        for j in range(junk_per_frame):
            seq = k * junk_per_frame + j + 1
            payload = pus.encode_function(noop, [])
            rig.radio.deliver(
                build_tc(
                    module_apid(1),
                    seq % 16384,
                    8,
                    1,
                    payload,
                    key=FORGER,
                    spi=1,
                    sequence_number=seq,
                ),
                -80.0,
            )
        if k % 25 == 0:  # a genuine command among the junk: its event must arrive
            genuine += 1
            good = build_tc(module_apid(1), 1, 8, 1, pus.encode_function(noop, []), key=KEY,
                            spi=1, sequence_number=genuine)  # fmt: skip
            rig.radio.deliver(good, -80.0)
        m.step()
        rig.prepare(0.02)
        plant.advance(0.02)
        rig.advance()
    for _ in range(100):  # let the downlink drain
        m.step()
        rig.prepare(0.02)
        plant.advance(0.02)
        rig.advance()
    comms = m.apps["comms"]
    assert comms.rejected == frames * junk_per_frame == 10_000  # type: ignore[attr-defined]
    assert m.core.dispatcher.noops == genuine == 10
    tms = [parse_tm(raw) for _, raw in rig.radio.air_out]
    failures = [p for p in tms if (p.service, p.subtype) == (1, 2)]
    duration_s = (frames + 100) * 0.02
    assert len(failures) <= budget.rejection_burst + budget.rejection_reports_per_s * duration_s
    assert comms.unreported >= 10_000 - len(failures)  # type: ignore[attr-defined]
    # every event that is not a security event was downlinked: none lost to the flood
    ids = {r.event_id for r in m.core.events.records()}
    other = [
        r for r in m.core.events.records()
        if f"{r.component}.{r.name}" not in SECURITY_EVENTS and r.severity >= 1
    ]  # fmt: skip
    sent = [
        pus.decode_tm_payload(p).event_id
        for p in tms
        if p.service == 5  # type: ignore[union-attr]
    ]
    assert comms.events_dropped == 0  # type: ignore[attr-defined]
    assert sorted(r.event_id for r in other) == sorted(e for e in sent if e in ids and e in
                                                      {r.event_id for r in other})  # fmt: skip
    assert sum(1 for r in other if r.name == "NOOP_RECEIVED") == genuine
    assert m.core.events.dropped == 0
