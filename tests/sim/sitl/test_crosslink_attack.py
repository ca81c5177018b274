"""An attacker on the UHF channel during a full SITL run (latched start: the real flight
apps, drivers, radios and swarm agreement): forged heartbeats in every module's name
(``crosslink-impostor``) and every genuine heartbeat replayed (``crosslink-replay``), sent
to every module just before two of the swarm's agreements (DEPLOYED→SEPARATION at 5 s,
LATCHED→MAPPING near 10.7 s). They are rejected and
counted, and the swarm's decisions (every module's phase times) are those of the same
run without the attack."""

from __future__ import annotations

from typing import Any

import pytest

from drivers.ccsds import pus
from drivers.ccsds.packets import parse_tm
from fsw.apps.swarm import CrosslinkSecurity, Swarm
from fsw.core.executive import FlightCore
from hal.packet_link import CrosslinkMessage
from sim.sitl.attack import IMPOSTOR_KEY, forge, is_crosslink
from sim.sitl.config import SitlConfig, parse_fault
from sim.sitl.groundlink import sitl_key
from sim.sitl.runner import SitlRun


def _run(*faults: str) -> tuple[SitlRun, dict[str, Any]]:
    cfg = SitlConfig(start="latched", max_s=12.0, plots=False,
                     faults=tuple(parse_fault(f) for f in faults))  # fmt: skip
    run = SitlRun(cfg, None, progress=False)
    return run, run.run()


@pytest.fixture(scope="module")
def runs() -> tuple[dict[str, Any], dict[str, Any], SitlRun]:
    _, clean = _run()
    run, attacked = _run("crosslink-impostor=4", "crosslink-replay=4.5", "crosslink-impostor=10.5")
    return clean, attacked, run


def test_forged_and_replayed_heartbeats_are_rejected_and_counted(
    runs: tuple[dict[str, Any], dict[str, Any], SitlRun],
) -> None:
    clean, attacked, _ = runs
    assert clean["crosslink_attack"] is None
    report = attacked["crosslink_attack"]
    sent = report["sent"]
    assert sent["crosslink-impostor"] == 2 * 3  # twice one forgery in each module's name
    assert sent["crosslink-replay"] >= 3 * 4  # about 1 Hz per module for 4.5 s
    # each attack packet in module m's name reaches the two other modules, which reject
    # it (m drops its own APID before authentication): exactly two rejections per packet
    assert sum(report["rejected"].values()) == 2 * sum(sent.values())
    assert all(report["rejected"][m] > 0 for m in ("1", "2", "3"))
    labels = [f["fault"] for f in attacked["faults"]]
    assert labels == ["crosslink-impostor=4", "crosslink-replay=4.5", "crosslink-impostor=10.5"]


def test_the_swarm_decides_as_without_the_attack(
    runs: tuple[dict[str, Any], dict[str, Any], SitlRun],
) -> None:
    clean, attacked, _ = runs
    assert "MAPPING" in clean["phases"]["1"]  # the agreement the attack aimed at happened
    assert attacked["phases"] == clean["phases"]
    assert attacked["final_modes"] == clean["final_modes"]
    assert attacked["safe_reasons"] == clean["safe_reasons"] == {}


def test_control_the_same_forgery_under_the_swarm_key_would_be_taken(
    runs: tuple[dict[str, Any], dict[str, Any], SitlRun],
) -> None:
    """The impostor's heartbeats are well formed and fresh: built from a heartbeat heard
    in the run, the same forgery tagged with the swarm key is taken by a module's swarm
    app (it then counts module 2 as ready for the next phase) — only the key refuses it."""
    _, _, run = runs
    module, genuine = next((m, p) for m, p in run.attacker.heard if m == 2)  # type: ignore[union-attr]
    receiver = Swarm(FlightCore({"module_id": 1}), None, CrosslinkSecurity(sitl_key(0, 0)))
    for key, taken in ((IMPOSTOR_KEY, False), (sitl_key(0, 0), True)):
        packet = forge(module, genuine, 5.0, key)
        assert packet is not None and is_crosslink(packet)
        report = pus.decode_tm_payload(parse_tm(packet))
        receiver.receive(CrosslinkMessage(module, 5.0, 5.0, tuple(report.samples)))  # type: ignore[union-attr]
        assert (2 in receiver.peers) is taken
    assert receiver.xl_rejected == 1
    peer = receiver.peers[2]
    assert peer.ready_for is not None and peer.ready_for is not peer.phase
