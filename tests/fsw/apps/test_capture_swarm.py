"""Capture sequencer from synthetic sensor histories; swarm agreement with a lost module."""

from __future__ import annotations

import numpy as np
import pytest

from fsw.apps.adcs import Adcs
from fsw.apps.capture import CaptureSequencer
from fsw.apps.comms import CROSSLINK_TOPIC
from fsw.apps.mapping import POSE_TOPIC
from fsw.apps.swarm import Swarm
from fsw.core.executive import FlightCore
from fsw.core.modes import Mode
from hal.devices.vision import PoseReading
from hal.packet_link import CrosslinkMessage
from tests.fsw.apps.fakes import FakeGripper, FakeLink, FakeTether

DT = 0.1


class Rig:
    """One module: core + ADCS (for its DETUMBLED flag) + swarm + sequencer on fakes."""

    def __init__(self, module: int = 1, swarm_enabled: bool = False) -> None:
        self.core = FlightCore({"module_id": module})
        self.link = FakeLink()
        self.adcs = self.core.add_component(Adcs(self.core, None))
        self.swarm = self.core.add_component(Swarm(self.core, self.link))
        self.core.parameters.set("swarm.ENABLED", swarm_enabled)
        self.tether, self.gripper = FakeTether(), FakeGripper()
        self.coverage = 0.0
        self.seq = self.core.add_component(
            CaptureSequencer(
                self.core, self.swarm, self.tether, self.gripper, lambda: self.coverage
            )
        )
        self.pose_topic = self.core.bus.topic(POSE_TOPIC, PoseReading)

    def pose(self, range_m: float) -> None:
        p = PoseReading(t_s=0.0, r_C_m=np.array([0.0, 0.0, range_m]),
                        q_CT=np.array([0, 0, 0, 1.0]), quality=1.0, target_seen=True)  # fmt: skip
        self.core.bus.publish(self.pose_topic, p)

    def tick(self, n: int = 1) -> None:
        for _ in range(n):
            self.swarm.step()
            self.seq.step()
            self.core.clock.advance(round(DT * 1e9))

    @property
    def mode(self) -> Mode:
        return self.core.modes.mode


def test_phases_follow_the_sensor_history() -> None:
    """Synthetic history: release dwell, detumbled rate, tensioning-pulse responses on the
    load pin (too few, then too sparse for the window, then TAUT_RESPONSES = 3 within
    TAUT_WINDOW_S = 2 s), target range closing, a held tension without contact (no wrap:
    the criterion is contact, not tension), the gripper's contact switch (wrap → engage →
    latch), dwell, coverage. Each phase is left exactly when its condition holds."""
    r = Rig()
    r.tick(5)
    assert r.mode is Mode.STOWED  # STOWED_DWELL_S = 1 s not yet over
    r.tick(6)
    assert r.mode is Mode.DEPLOYED
    r.tick(30)
    assert r.mode is Mode.DEPLOYED  # not detumbled
    r.adcs.set_tlm(Adcs.DETUMBLED, True)
    r.tick(25)
    assert r.mode is Mode.SEPARATION  # after DETUMBLE_HOLD_S = 2 s

    def response(gap: int) -> None:  # one load-pin sample seeing a pulse, then `gap` quiet
        r.tether.tension_n = 0.2
        r.tick(1)
        r.tether.tension_n = 0.0
        r.tick(gap)

    response(4)
    response(4)
    assert r.mode is Mode.SEPARATION  # 2 responses < TAUT_RESPONSES = 3
    r.tick(30)
    for _ in range(4):  # one response every 1.5 s: at most 2 in any 2 s window
        response(14)
    assert r.mode is Mode.SEPARATION
    response(4)
    response(4)
    response(1)
    assert r.mode is Mode.APPROACH  # 3 responses within 2 s
    r.pose(10.0)
    r.tick(3)
    assert r.mode is Mode.APPROACH
    r.pose(2.4)  # ≤ CAPTURE_RANGE_M = 2.5 m: contact phase
    r.tick(2)
    assert r.mode is Mode.CAPTURE
    r.tether.tension_n = 1.5  # a held tension is no wrap (no contact, target 2.4 m off)
    r.tick(10)
    assert r.mode is Mode.CAPTURE and r.gripper.engaged == 0
    r.gripper.contact = True  # the spine pad touches the target
    r.tick(3)
    assert r.mode is Mode.LATCHED and r.gripper.engaged == 1
    r.tick(52)
    assert r.mode is Mode.MAPPING  # LATCHED_DWELL_S = 5 s
    r.coverage = 0.97
    r.tick(2)
    assert r.mode is Mode.MAPPING  # MAP_DONE_COVERAGE = 0.98 of the team's map cells
    r.coverage = 0.98
    r.tick(2)
    assert r.mode is Mode.DISPOSAL
    done = [e.args["phase"] for e in r.core.events.records() if e.name == "PHASE_DONE"]
    assert done == ["STOWED", "DEPLOYED", "SEPARATION", "APPROACH", "CAPTURE", "LATCHED",
                    "MAPPING"]  # fmt: skip


def _to_capture(r: Rig) -> None:
    for m in (Mode.DEPLOYED, Mode.SEPARATION, Mode.APPROACH, Mode.CAPTURE):
        r.core.modes.request(m, "test")


def test_contact_spike_and_close_range_is_a_wrap() -> None:
    """Without the contact switch: a contact spike (≥ CONTACT_TENSION_N, here 350 N for one
    sample, then slack — what the SITL's load pin shows at contact) with the target within
    WRAP_RANGE_M = 1 m is a wrap; the spike alone (target 2 m off) or the range alone is
    not."""
    r = Rig()
    _to_capture(r)
    r.tick(1)
    r.pose(2.0)
    r.tether.tension_n = 350.0
    r.tick(1)
    r.tether.tension_n = 0.0
    r.tick(3)
    assert r.gripper.engaged == 0  # spike, but far
    r.pose(0.8)
    r.tick(3)
    assert r.mode is Mode.LATCHED and r.gripper.engaged == 1  # the spike was in CAPTURE
    s = Rig()
    _to_capture(s)
    s.pose(0.8)
    s.tick(10)
    assert s.mode is Mode.CAPTURE and s.gripper.engaged == 0  # close but no contact


def test_gripper_contact_in_approach_is_contact() -> None:
    """APPROACH → CAPTURE on the gripper's contact switch (no range, no tension jump)."""
    r = Rig()
    for m in (Mode.DEPLOYED, Mode.SEPARATION, Mode.APPROACH):
        r.core.modes.request(m, "test")
    r.tick(5)
    assert r.mode is Mode.APPROACH
    r.gripper.contact = True
    r.tick(1)
    assert r.mode is Mode.CAPTURE


def test_capture_without_latch_backs_off_to_approach() -> None:
    """No latch within CAPTURE_TIMEOUT_S: CAPTURE_ABORT and back to APPROACH (retry)."""
    r = Rig()
    r.core.parameters.set("capture.CAPTURE_TIMEOUT_S", 3.0)
    r.gripper.latch_on_engage = False
    _to_capture(r)
    r.gripper.contact = True  # a touch: wrap, ENGAGE, but the spines do not hold
    r.tick(2)
    r.gripper.contact = False  # bounced off
    r.tick(40)
    assert "capture.CAPTURE_ABORT" in r.core.events.names()
    assert r.mode is Mode.APPROACH


def test_lost_latch_goes_safe() -> None:
    """Latched, then the gripper reports no latch: LATCH_LOST and SAFE."""
    r = Rig()
    _to_capture(r)
    r.gripper.contact = True
    r.tick(8)
    assert r.mode is Mode.LATCHED
    r.gripper.latched = False
    r.gripper.contact = False
    r.tick(60)
    assert r.mode is Mode.SAFE and "capture.LATCH_LOST" in r.core.events.names()


def connect(rigs: list[Rig], alive: set[int]) -> None:
    """Deliver each heartbeat sent since the last call to every other live module."""
    for src in rigs:
        sent, src.link.crosslink = src.link.crosslink, []
        mid = src.core.config.module_id
        if mid not in alive:
            continue
        for t, samples in sent:
            for dst in rigs:
                did = dst.core.config.module_id
                if dst is not src and did in alive:
                    topic = dst.core.bus.topic(CROSSLINK_TOPIC, CrosslinkMessage)
                    now = dst.core.clock.now_ns() * 1e-9
                    dst.core.bus.publish(topic, CrosslinkMessage(mid, t, now, tuple(samples)))


def run_swarm(lose_at: float | None, seconds: float) -> list[list[tuple[float, Mode]]]:
    rigs = [Rig(m, swarm_enabled=True) for m in (1, 2, 3)]
    for r in rigs:
        for m in (Mode.DEPLOYED, Mode.SEPARATION):
            r.core.modes.request(m, "test")
    alive = {1, 2, 3}
    history: list[list[tuple[float, Mode]]] = [[] for _ in rigs]
    for k in range(round(seconds / DT)):
        t = k * DT
        if lose_at is not None and t >= lose_at:
            alive.discard(3)
        if t >= 8.0:  # modules 1 and 2 taut at 8 s; module 3 only at 20 s
            rigs[0].tether.tension_n = rigs[1].tether.tension_n = 0.2
        if t >= 20.0:
            rigs[2].tether.tension_n = 0.2
        for i, r in enumerate(rigs):
            if r.core.config.module_id in alive:
                r.tick()
            else:
                r.core.clock.advance(round(DT * 1e9))
            if not history[i] or history[i][-1][1] is not r.mode:
                history[i].append((round(t, 3), r.mode))
        connect(rigs, alive)
    return history


def test_swarm_waits_for_every_live_module() -> None:
    """All three alive: nobody enters APPROACH before module 3 is taut (its third load-pin
    response at 20.2 s: TAUT_RESPONSES = 3 samples at 10 Hz from 20 s)."""
    h = run_swarm(None, 30.0)
    for module in h:
        t_approach = next(t for t, m in module if m is Mode.APPROACH)
        assert 20.2 <= t_approach <= 22.5


def test_swarm_drops_a_silent_module_and_carries_on() -> None:
    """Module 3 goes silent at 10 s: TIMEOUT_S (5 s) after its last heartbeat (sent within
    HEARTBEAT_PERIOD_S = 1 s before) modules 1 and 2 drop it and agree on APPROACH on
    their own — between 14 s and 16.5 s — without any master."""
    h = run_swarm(10.0, 20.0)
    for module in h[:2]:
        t_approach = next(t for t, m in module if m is Mode.APPROACH)
        assert 14.0 <= t_approach <= 16.5
    assert all(m is not Mode.APPROACH for _, m in h[2])


def test_swarm_is_deterministic() -> None:
    """Same inputs, same transition times (message handling and timeouts use only the
    clock and the received messages)."""
    assert run_swarm(10.0, 20.0) == run_swarm(10.0, 20.0)


def test_map_claims_travel_in_the_heartbeats_and_lapse_with_a_lost_peer() -> None:
    """Each module's map claim and mapped cells reach the others in its heartbeat; a
    module that goes silent stops counting: its claim and cells lapse (taken over)."""
    rigs = [Rig(m, swarm_enabled=True) for m in (1, 2, 3)]
    swarms = [r.swarm for r in rigs]
    swarms[1].set_map_claim(7, 0b1010)
    swarms[2].set_map_claim(None, 1 << 40)
    alive = {1, 2, 3}
    for _ in range(round(3.0 / DT)):
        for r in rigs:
            r.tick()
        connect(rigs, alive)
    assert swarms[0].peer_map_claims() == {2: 7}
    assert swarms[0].peer_map_done() == 0b1010 | (1 << 40)
    alive.discard(2)
    for _ in range(round(8.0 / DT)):
        for r in rigs:
            r.tick()
        connect(rigs, alive)
    assert swarms[0].peer_map_claims() == {} and swarms[0].peer_map_done() == 1 << 40
    with pytest.raises(ValueError, match="out of range"):
        swarms[0].set_map_claim(300, 0)
