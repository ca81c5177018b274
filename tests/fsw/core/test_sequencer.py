"""Stored sequences: validated entirely before they run (line + reason), then executed at
their time tags by the sequencer task."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fsw.core.executive import FlightCore
from fsw.core.modes import Mode
from fsw.core.sequencer import SequenceError, compile_sequence, parse_text

S = 1_000_000_000

GOOD = """
# deploy, then spread
R 0     modes.SET_MODE mode=DEPLOYED
R 1.5   cmd.NOOP
A 4.0   modes.SET_MODE mode=SEPARATION   # absolute
R 0.5   cmd.NOOP
"""


@pytest.mark.parametrize(
    ("text", "line", "reason"),
    [
        ("R 0 cmd.NOOP\nR 1 modes.SET_MOD mode=SAFE", 2, "unknown command 'modes.SET_MOD'"),
        ("R 0 modes.SET_MODE mode=WARP", 1, "argument 'mode' = 'WARP'"),
        ("R 0 scheduler.RESTART_TASK", 1, "argument 'task' is missing"),
        ("A 10 cmd.NOOP\nR 1 cmd.NOOP\nA 10.5 cmd.NOOP", 3, "10.5 s is before the previous"),
        ("R -1 cmd.NOOP", 1, "relative time -1 s is negative"),
        ("X 1 cmd.NOOP", 1, "time tag 'X'"),
        ("R soon cmd.NOOP", 1, "time 'soon'"),
        ("R 1", 1, "expected 'R|A <seconds> <command>"),
        ("R 1 cmd.NOOP junk", 1, "argument 'junk': expected name=value"),
        ("# nothing\n", 0, "no commands"),
        ("R nan cmd.NOOP", 1, "rel_s"),
    ],
)
def test_bad_sequences_are_rejected_with_line_and_reason(text: str, line: int, reason: str) -> None:
    """Every kind of bad line is found before anything runs; nothing is stored."""
    core = FlightCore()
    with pytest.raises(SequenceError) as info:
        core.sequencer.load(0, text)
    assert info.value.line == line and reason in str(info.value)
    assert 0 not in core.sequencer.slots
    assert core.events.names()[-1] == "sequencer.REJECTED"


def test_sequence_runs_at_its_time_tags() -> None:
    """Relative tags count from the previous command's scheduled time, absolute tags are
    flight-clock seconds; commands go out at the sequencer task's first activation at or
    after their time (10 Hz group: 100 ms resolution)."""
    core = FlightCore()
    core.start()
    core.sequencer.load(3, GOOD)
    sent: list[tuple[float, str]] = []
    core.events.subscribe(
        lambda r: r.name == "SENT" and sent.append((core.clock.now_ns() / S, r.args["command"]))
    )
    assert core.command("sequencer.START_SEQUENCE", {"slot": 3}).ok
    core.run(until_ns=6 * S)
    assert sent == [
        (0.0, "modes.SET_MODE"),
        (1.5, "cmd.NOOP"),
        (4.0, "modes.SET_MODE"),
        (4.5, "cmd.NOOP"),
    ]
    assert core.modes.mode is Mode.SEPARATION
    assert "sequencer.COMPLETED" in core.events.names()
    assert core.telemetry.channel("sequencer.STATE").value == "idle"


def test_failed_command_aborts_and_late_start_is_refused() -> None:
    """A command that fails at execution aborts the sequence at its line; starting after
    an absolute tag has passed is refused with the line."""
    core = FlightCore()
    core.start()
    core.sequencer.load(1, "R 0 modes.SET_MODE mode=CAPTURE\nR 1 cmd.NOOP")
    core.command("sequencer.START_SEQUENCE", {"slot": 1})
    core.run(frames=10)
    aborted = [r for r in core.events.records() if r.name == "ABORTED"]
    assert len(aborted) == 1 and "line 1" in aborted[0].text and core.sequencer.sent == 1
    core.sequencer.load(2, "A 0.1 cmd.NOOP")
    response = core.command("sequencer.START_SEQUENCE", {"slot": 2})
    assert not response.ok and "line 1: absolute time 0.1 s is before" in response.message


@given(st.text(max_size=200))
def test_parser_never_fails_except_with_a_sequence_error(text: str) -> None:
    """Any text parses into a sequence or raises SequenceError — no other exception."""
    core = FlightCore()
    try:
        compile_sequence(parse_text(text), core.dispatcher)
    except SequenceError as error:
        assert error.line >= 0 and error.reason
