"""The gripper and tether drivers (drivers/payload_devices.py, drivers/can/payload.dbc)
against a minimal device side over an in-memory CAN hub; the swarm heartbeat decoder
against arbitrary crosslink content."""

from __future__ import annotations

from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.payload_devices import GripperDriver, TetherSensorDriver, payload_codec
from drivers.transports import MemoryCanHub
from fsw.apps.swarm import Swarm
from fsw.core.executive import FlightCore
from hal.health import Fault
from hal.packet_link import CrosslinkMessage


class Device:
    """Device side: answers GRIPPER_CMD / TETHER_REQ with the DBC's reply, echoing Counter."""

    def __init__(self, hub: MemoryCanHub, tension_n: float = 0.75) -> None:
        self.node = hub.node("device")
        self.node.set_service(self.service)
        self.codec = payload_codec()
        self.latched = False
        self.tension_n = tension_n
        self.mute = False

    def service(self) -> None:
        while (frame := self.node.receive(0.0)) is not None:
            msg = self.codec.decode(frame)
            if self.mute:
                continue
            counter = msg.signals["Counter"]
            if msg.name == "GRIPPER_CMD":
                action = int(msg.signals["Action"])
                self.latched = {0: self.latched, 1: True, 2: False}[action]
                sig: dict[str, Any] = {"Latched": int(self.latched), "Contact": int(self.latched),
                                       "EngagedFraction": 0.9 if self.latched else 0.0,
                                       "MotorCurrent": 0.1, "Counter": counter}  # fmt: skip
                self.node.send(self.codec.encode("GRIPPER_TLM", msg.node, sig))
            elif msg.name == "TETHER_REQ":
                sig = {"Tension": self.tension_n, "DeployedLength": 2.0, "Counter": counter}
                self.node.send(self.codec.encode("TETHER_TLM", msg.node, sig))


def test_gripper_engage_release_and_telemetry() -> None:
    """Engage latches, release unlatches; telemetry decodes the DBC signals."""
    hub = MemoryCanHub()
    dev = Device(hub)
    g = GripperDriver(hub.node("obc"), 0, lambda: 1.0)
    assert g.engage().ok
    t = g.read_telemetry()
    assert t.valid and t.latched and t.contact and abs(t.engaged_fraction - 0.9) < 0.005
    assert g.release().ok and not g.read_telemetry().latched
    assert dev.latched is False


def test_tether_tension_and_timeout() -> None:
    """Tension arrives with 0.1 mN resolution; a silent device gives an invalid reading
    with Fault.TIMEOUT, never an exception."""
    hub = MemoryCanHub()
    dev = Device(hub, tension_n=1.2345)
    s = TetherSensorDriver(hub.node("obc"), 0, lambda: 2.0)
    r = s.read()
    assert r.valid and abs(r.tension_n - 1.2345) < 1e-4 and r.deployed_length_m == 2.0
    dev.mute = True
    r = s.read()
    assert not r.valid and r.fault is Fault.TIMEOUT


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.one_of(st.sampled_from([0x2701, 0x2702, 0x2703]), st.integers(0, 0xFFFF)),
            st.sampled_from(["u8", "u32", "f64", "str"]),
            st.one_of(st.integers(-10, 300), st.floats(allow_nan=True), st.text(max_size=5)),
        ),
        max_size=6,
    ),
    st.integers(1, 3),
)
def test_heartbeat_decoder_never_raises(samples: list[tuple[int, str, Any]], src: int) -> None:
    """Arbitrary crosslink content either updates a peer with a valid phase or is
    refused with BAD_HEARTBEAT; it never raises and never invents a phase."""
    core = FlightCore({"module_id": 1})
    swarm = core.add_component(Swarm(core, None))
    swarm.receive(CrosslinkMessage(src, 0.0, 0.0, tuple(samples)))
    if src == 1:
        assert swarm.peers == {}
    elif src in swarm.peers:
        values = {cid: v for cid, _, v in samples}
        code = values[swarm.gid(Swarm.PHASE)]
        assert swarm.peers[src].phase is list(type(swarm.peers[src].phase))[int(code)]
        assert 0 <= int(code) < len(type(swarm.peers[src].phase))
    else:
        assert "swarm.BAD_HEARTBEAT" in core.events.names()
