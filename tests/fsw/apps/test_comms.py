"""Comms over a fake link; the driver-side packet link against random bytes."""

from __future__ import annotations

from dataclasses import dataclass, field

from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.packet_link import RadioPacketLink
from fsw.apps.comms import Comms
from fsw.core.executive import FlightCore
from fsw.core.modes import Mode
from hal.devices.radio import RadioPacket
from hal.health import CommandResult
from hal.packet_link import LinkRejection, Telecommand
from tests.fsw.apps.fakes import FakeLink, step_core


def make() -> tuple[FlightCore, Comms, FakeLink]:
    core = FlightCore({"module_id": 1})
    link = FakeLink()
    comms = core.add_component(Comms(core, link))
    core.scheduler.add_task("comms", comms.step, "fast")
    core.start()
    return core, comms, link


def test_command_runs_by_position_and_completion_is_reported() -> None:
    """TC args are positional (wire order = declared order): modes.SET_MODE('DEPLOYED')
    changes the mode and a success completion goes back; a bad one fails with a report."""
    core, _comms, link = make()
    op = core.dispatcher.lookup("modes.SET_MODE").opcode
    link.inbox.commands.append(Telecommand(op, (("str", "DEPLOYED"),), 0.0, "ref1"))
    link.inbox.commands.append(Telecommand(op, (("str", "MAPPING"),), 0.0, "ref2"))
    step_core(core)
    assert core.modes.mode is Mode.DEPLOYED
    assert [(c, ok) for c, ok, _ in [(c.ref, ok, d) for c, ok, d in link.completions]] == [
        ("ref1", True), ("ref2", False)
    ]  # fmt: skip


def test_rejections_become_events_and_counters() -> None:
    """Each acceptor rejection: a TC_REJECTED event and a per-reason counter."""
    core, _comms, link = make()
    link.inbox.rejections += [LinkRejection("bad_tag", "MAC", 0.0)] * 2
    link.inbox.rejections.append(LinkRejection("replayed", "seq 4", 0.0))
    step_core(core)
    assert core.events.names().count("comms.TC_REJECTED") == 3
    assert core.telemetry.channel("comms.REJECTIONS").value == {"bad_tag": 2, "replayed": 1}


def test_housekeeping_once_per_second_not_per_frame() -> None:
    """At 50 Hz frames with HK_PERIOD_S = 1 s: reports at t = 0, 1, 2 only; each is one
    component's structure (SID = component id), sent again only when one of its channels
    was written since: modes (written once, at boot) goes down once."""
    core, _comms, link = make()
    step_core(core, 125)
    assert len({t for t, *_ in link.structures}) == 3
    modes_sid = core.modes.component_id
    sids_per_report = [[sid for t, sid, _, _ in link.structures if t == u] for u in (0, 1, 2)]
    assert modes_sid in sids_per_report[0]
    assert all(modes_sid not in sids for sids in sids_per_report[1:])
    assert all(len(set(sids)) == len(sids) for sids in sids_per_report)


def test_structure_is_every_channel_in_declared_order_and_type() -> None:
    """A structure holds all of its component's channels, ordered by local id, each in
    its one wire type; the validity mask marks exactly the channels holding a value."""
    core, _comms, link = make()
    step_core(core, 3)
    sid = core.modes.component_id
    _, _, mask, values = next(r for r in link.structures if r[1] == sid)
    layout = sorted(core.modes.TELEMETRY.values(), key=lambda spec: spec.local_id)
    assert [spec.name for spec in layout] == ["MODE", "TRANSITIONS_COUNT", "REJECTED_COUNT"]
    assert [t for t, _ in values] == ["str", "u64", "u64"]
    channels = [core.telemetry.channel(core.modes.gid(spec)) for spec in layout]
    assert mask == sum(1 << i for i, ch in enumerate(channels) if ch.value is not None)
    assert values[0][1] == core.telemetry.channel("modes.MODE").value == core.modes.mode.value


def test_events_are_downlinked_with_pus_severity() -> None:
    """A WARNING event goes down as TM[5,2] with its id and its declared parameters."""
    core, _comms, link = make()
    core.command("modes.SET_MODE", {"mode": "CAPTURE"})  # rejected: WARNING event
    step_core(core)
    sev = {eid: s for _, eid, _, s in link.events}
    rid = core.modes.gid(core.modes.TRANSITION_REJECTED)
    assert sev[rid] == 2
    args = next(a for _, eid, a, _ in link.events if eid == rid)
    assert [t for t, _ in args] == ["str"]  # 'mode change rejected: {reason}'
    assert "CAPTURE" in args[0][1]


@dataclass
class ByteRadio:
    """A radio that hands out given packets (the link's view of the UHF driver)."""

    rx: list[bytes] = field(default_factory=list)
    sent: list[bytes] = field(default_factory=list)

    def receive_packets(self) -> list[RadioPacket]:
        out, self.rx = [RadioPacket(d, 0.0) for d in self.rx], []
        return out

    def send_packet(self, data: bytes) -> CommandResult:
        self.sent.append(data)
        return CommandResult(True, 0.0)

    def set_beacon(self, enabled: bool, period_s: float, payload: bytes) -> CommandResult:
        return CommandResult(True, 0.0)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.binary(min_size=0, max_size=200), max_size=5))
def test_packet_link_survives_random_bytes(packets: list[bytes]) -> None:
    """Whatever arrives over the air, poll never raises, runs no command, and counts it."""
    radio = ByteRadio(list(packets))
    link = RadioPacketLink(radio, 1, bytes(range(32)))  # type: ignore[arg-type]
    inbox = link.poll(0.0)
    assert inbox.commands == []
    assert link.counters().get("rx_packets", 0) == len(packets)
