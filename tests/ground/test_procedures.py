"""Operator procedures: validation with named errors, and the runner against a fake module
and against the real ground station over an emulated radio link.

The fake module is a closed-form plant: after the ground's command reaches it, its
battery voltage rises linearly (7.0 V + 0.1 V/s), so the expected wait end time is exact.
"""

import contextlib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.ccsds.auth import Accepted, TelecommandAcceptor
from drivers.ccsds.framing import KissDeframer, encode_frame
from drivers.ccsds.source import TelemetrySource
from ground.archive import Archive
from ground.link import LinkConfig, RadioLink
from ground.procedures import (
    ProcedureRunner,
    StationLink,
    Status,
    check_procedure,
    load_procedure,
    parse_procedure,
)
from ground.station import GroundStation
from tests.ground.conftest import KEYS, hk

PROC = {
    "name": "charge then inflate",
    "steps": [
        {"action": "send", "module": 1, "command": "comms.NOOP"},
        {
            "action": "wait",
            "module": 1,
            "channel": "power.battery_v",
            "op": ">=",
            "value": 7.5,
            "timeout_s": 20.0,
        },
        {
            "action": "send",
            "module": 1,
            "command": "disposal.INFLATE",
            "args": {"valve": 1},
            "arm": True,
        },
        {"action": "send", "module": 1, "command": "disposal.INFLATE", "args": {"valve": 1}},
        {"action": "delay", "duration_s": 2.0},
        {"action": "check", "module": 1, "channel": "power.battery_v", "op": ">", "value": 7.0},
    ],
}


class FakeModuleLink:
    """Battery starts charging when NOOP is received; records every command."""

    def __init__(self):
        self.sent = []
        self.charge_from = None

    def send_command(self, module, command, args, t_s, *, arm=False):
        self.sent.append((t_s, module, command, dict(args), arm))
        if command == "comms.NOOP":
            self.charge_from = t_s

    def telemetry(self, module, channel, t_s):
        if self.charge_from is None:
            return (t_s, 6.9)
        return (t_s, 7.0 + 0.1 * (t_s - self.charge_from))


def test_runner_against_fake_module():
    link = FakeModuleLink()
    runner = ProcedureRunner(parse_procedure(PROC), link, start_s=10.0)
    assert runner.run(dt_s=0.5, until_s=100.0) is Status.PASSED
    wait = runner.results[1]
    assert wait.status == "passed" and wait.ended_s == pytest.approx(15.0)  # 7.0 + 0.1*5 = 7.5
    assert [s[2:5] for s in link.sent] == [
        ("comms.NOOP", {}, False),
        ("disposal.INFLATE", {"valve": 1}, True),
        ("disposal.INFLATE", {"valve": 1}, False),
    ]
    assert runner.results[4].ended_s - runner.results[4].started_s == pytest.approx(2.0)


def test_wait_times_out_and_aborts_the_rest():
    proc = parse_procedure(
        {
            "name": "x",
            "steps": [
                {
                    "action": "wait",
                    "module": 1,
                    "channel": "power.battery_v",
                    "op": ">",
                    "value": 9.0,
                    "timeout_s": 3.0,
                },
                {"action": "send", "module": 1, "command": "comms.NOOP"},
            ],
        }
    )
    link = FakeModuleLink()
    runner = ProcedureRunner(proc, link)
    assert runner.run(0.25, 60.0) is Status.FAILED
    assert runner.results[0].status == "failed" and runner.results[0].ended_s == 3.0
    assert "timed out after 3.0 s" in runner.results[0].detail
    assert runner.results[1].status == "skipped" and link.sent == []
    assert runner.report()["ok"] is False


@pytest.mark.parametrize(
    ("steps", "match"),
    [
        ([{"action": "launch"}], r"step 1.*action"),
        (
            [
                {
                    "action": "wait",
                    "module": 1,
                    "channel": "a",
                    "op": "~",
                    "value": 1,
                    "timeout_s": 1,
                }
            ],
            r"step 1 \(wait\) op = '~'",
        ),
        (
            [
                {
                    "action": "wait",
                    "module": 1,
                    "channel": "a",
                    "op": ">",
                    "value": 1,
                    "timeout_s": -1,
                }
            ],
            r"step 1 \(wait\) timeout_s = -1",
        ),
        ([{"action": "send", "module": 0, "command": "x"}], r"step 1 \(send\) module = 0"),
        ([{"action": "delay", "duration_s": 1, "colour": "red"}], r"colour"),
        ([], r"steps"),
    ],
)
def test_bad_procedures_get_named_errors(steps, match):
    with pytest.raises(ValueError, match=match):
        parse_procedure({"name": "bad", "steps": steps})


def test_toml_file_and_dictionary_check(tmp_path, dictionary):
    path = tmp_path / "p.toml"
    path.write_text(
        'name = "p"\n[[steps]]\naction = "send"\nmodule = 1\ncommand = "adcs.SET_GAIN"\n'
        'args = { kp = 20.0, axis = 0 }\n[[steps]]\naction = "check"\nmodule = 1\n'
        'channel = "power.nope"\nop = ">"\nvalue = 1\n'
        '[[steps]]\naction = "send"\nmodule = 1\ncommand = "comms.NOOP"\narm = true\n'
    )
    problems = check_procedure(load_procedure(path), dictionary)
    assert len(problems) == 3
    assert "step 1" in problems[0] and "'kp' = 20.0: out of range" in problems[0]
    assert "step 2" in problems[1] and "power.nope" in problems[1]
    assert "step 3" in problems[2] and "not critical" in problems[2]
    path.write_text("name = [")
    with pytest.raises(ValueError, match="not valid TOML"):
        load_procedure(path)


def test_procedure_over_station_and_radio_link_end_to_end(dictionary):
    """Ground station + 9600 bit/s link with 0.2 s latency + a module that runs the real
    acceptor: the critical command executes only after its arm, within the window."""
    link = RadioLink.create(1, uplink=LinkConfig(latency_s=0.2), downlink=LinkConfig(latency_s=0.2))
    station = GroundStation(dictionary, KEYS, Archive(first_seq=0))
    sl = StationLink(station, {1: link})
    acceptor = TelecommandAcceptor(1, KEYS[1], critical_opcodes=frozenset({1281}))
    deframer, src = KissDeframer(), TelemetrySource(1)
    executed = []
    state = {"charging_from": None}

    def plant(t):
        for frame in sl.uplink_deliveries(1, t):
            for pkt in deframer.feed(frame):
                result = acceptor.accept(pkt, t)
                if isinstance(result, Accepted) and result.packet.subtype == 1:
                    executed.append((t, result.command.opcode))
                    if result.command.opcode == 1537:
                        state["charging_from"] = t
        if abs(t * 10 - round(t * 10)) < 1e-9 and round(t * 10) % 5 == 0:  # HK at 2 Hz
            v = 6.9 if state["charging_from"] is None else 7.0 + 0.1 * (t - state["charging_from"])
            sl.downlink_send(1, t, encode_frame(hk(src, t, {769: v})))
        sl.pump(t)

    runner = ProcedureRunner(parse_procedure(PROC), sl)
    assert runner.run(dt_s=0.1, until_s=60.0, advance=plant) is Status.PASSED, runner.report()
    assert [op for _, op in executed] == [1537, 1281]
    assert acceptor.accepted == 3 and sum(acceptor.counters.values()) == 0
    assert station.archive.count("packets") + station.archive.missing_total() == src.packets_built


@settings(deadline=None, max_examples=300)
@given(
    st.recursive(
        st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=6),
        lambda c: (
            st.lists(c, max_size=3)
            | st.dictionaries(
                st.sampled_from(
                    [
                        "name",
                        "steps",
                        "action",
                        "module",
                        "command",
                        "op",
                        "value",
                        "timeout_s",
                        "duration_s",
                        "channel",
                        "at_s",
                        "args",
                    ]
                ),
                c,
                max_size=6,
            )
        ),
        max_leaves=25,
    )
)
def test_procedure_validator_on_random_data_gives_value_error_only(data):
    with contextlib.suppress(ValueError):
        parse_procedure(data)
