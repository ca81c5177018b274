"""Crosslink under attack: three flight modules (real drivers, radio emulators, packet
links, swarm apps) hear each other over a shared channel; an impostor transmits forged
heartbeats in module 2's name and replays module 2's recorded ones, also after module 1
restarts on the same storage. Every forged and replayed heartbeat is rejected and
counted, and module 1's view of the swarm — every peer's phase and proposal each frame,
and every agreement — is what it is in the same run without the attacker."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from drivers.ccsds import pus
from drivers.ccsds.packets import parse_tm
from drivers.ccsds.source import TelemetrySource
from drivers.packet_link import CROSSLINK_SID
from fsw.flight import FlightConfig, build_module, memory_transports
from fsw.flight.config import KeysConfig
from sim.devices.plant import StandalonePlant
from sim.devices.rig import InMemoryRig

SWARM_KEY = bytes(range(200, 232))
FRAMES = 150
FLUSH = 20  # frames at the end without attack: the medium rate group takes what is queued


def _module(mid: int, state: Path | None) -> tuple[Any, InMemoryRig, StandalonePlant]:
    plant = StandalonePlant()
    rig = InMemoryRig(plant)
    config = FlightConfig.for_module(mid)
    if state is not None:
        config = config.model_copy(update={"keys": KeysConfig(state_file=str(state))})
    key = bytes((b + mid) % 256 for b in range(32))
    m = build_module(config, memory_transports(rig), key=key, swarm_key=SWARM_KEY)
    return m, rig, plant


def _is_heartbeat(packet: bytes) -> bool:
    tm = parse_tm(packet)
    if (tm.service, tm.subtype) != (3, pus.HK_REPORT):
        return False
    report = pus.decode_tm_payload(tm)
    return getattr(report, "structure_id", None) == CROSSLINK_SID


def _fly(tmp: Path, attack: bool, restart_at: int | None = None) -> dict[str, Any]:
    nodes = [_module(mid, tmp / f"m{mid}" if mid == 1 else None) for mid in (1, 2, 3)]
    seen = [0, 0, 0]
    recorded: list[bytes] = []
    impostor = TelemetrySource(2, first_seq=100)
    view: list[Any] = []
    swarm_ids = nodes[0][0].apps["swarm"]._ids + nodes[0][0].apps["swarm"]._xl_ids
    for k in range(FRAMES):
        if restart_at is not None and k == restart_at:
            nodes[0] = _module(1, tmp / "m1")
            seen[0] = 0
        for m, rig, plant in nodes:
            m.step()
            rig.prepare(0.02)
            plant.advance(0.02)
            rig.advance()
        for i, (_m, rig, _p) in enumerate(nodes):  # the shared channel
            new = rig.radio.air_out[seen[i] :]
            seen[i] = len(rig.radio.air_out)
            for _, packet in new:
                if i == 1 and k < 60 and _is_heartbeat(packet):
                    recorded.append(packet)
                for j, (_m2, other, _p2) in enumerate(nodes):
                    if j != i:
                        other.radio.deliver(packet, -80.0)
        if attack and 60 <= k < FRAMES - FLUSH:
            target = nodes[0][1].radio
            if recorded:
                target.deliver(recorded[k % len(recorded)], -80.0)  # replay
            forged = [(swarm_ids[0], "u8", 0), (swarm_ids[1], "u8", 255), (swarm_ids[2], "u32", 9),
                      (swarm_ids[3], "u64", 2**63), (swarm_ids[4], "str", "00" * 16)]  # fmt: skip
            target.deliver(impostor.housekeeping(k * 0.02, forged, CROSSLINK_SID), -80.0)
            target.deliver(impostor.housekeeping(k * 0.02, forged[:3], CROSSLINK_SID), -80.0)
        swarm = nodes[0][0].apps["swarm"]
        view.append(sorted((p.module, p.phase, p.ready_for, p.alive) for p in swarm.peers.values()))
    swarm = nodes[0][0].apps["swarm"]
    return {"view": view, "rejected": swarm.xl_rejected, "events": nodes[0][0].core.events}


def test_impostor_and_replays_are_rejected_and_change_no_decision(tmp_path: Path) -> None:
    clean = _fly(tmp_path / "clean", attack=False)
    attacked = _fly(tmp_path / "attacked", attack=True)
    assert clean["rejected"] == 0
    assert attacked["view"] == clean["view"]
    assert attacked["rejected"] == 3 * (FRAMES - FLUSH - 60)  # every forgery and replay counted
    assert "swarm.CROSSLINK_REJECTED" in attacked["events"].names()
    assert any(len(v) == 2 for v in clean["view"])  # the peers were heard at all


def test_replays_after_a_restart_of_the_receiver_are_rejected(tmp_path: Path) -> None:
    """Module 1 restarts at frame 100 on the same storage; the recorded heartbeats of
    module 2 replayed to it afterwards are still refused (per-sender window persisted)."""
    clean = _fly(tmp_path / "clean", attack=False, restart_at=100)
    attacked = _fly(tmp_path / "attacked", attack=True, restart_at=100)
    assert attacked["view"] == clean["view"]
    assert attacked["rejected"] == 3 * (FRAMES - FLUSH - 100)  # the new boot refused every one
