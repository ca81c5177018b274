"""PUS service 11 on board: release order, enable/disable/reset, all-or-nothing inserts.

Reference: ECSS-E-ST-70-41C §6.11 (time-based scheduling) semantics as implemented in
drivers/ccsds/schedule.py; a model check against sorting by (time, insertion order).
"""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.ccsds import pus
from drivers.ccsds.auth import Accepted, TelecommandAcceptor
from drivers.ccsds.packets import build_plain_tc, build_tc
from drivers.ccsds.schedule import TimeBasedSchedule

KEY = bytes(range(32))


def _insert(items):
    acts = [(t, build_plain_tc(1, 0, 8, 1, pus.encode_function(op))) for t, op in items]
    return pus.decode_tc_payload(11, 4, pus.encode_schedule_insert(acts))


@settings(deadline=None)
@given(
    st.lists(st.tuples(st.integers(0, 100), st.integers(0, 9)), max_size=30), st.integers(0, 120)
)
def test_release_order_matches_a_stable_sort(items, now):
    sched = TimeBasedSchedule()
    sched.insert(_insert([(float(t), op) for t, op in items]), 0.0)
    due = sched.due(float(now))
    expected = sorted([(t, i, op) for i, (t, op) in enumerate(items) if t <= now])
    assert [(r.release_t_s, r.command.opcode) for r in due] == [(t, op) for t, _, op in expected]
    assert len(sched) == len(items) - len(expected)


def test_enable_disable_reset():
    sched = TimeBasedSchedule()
    sched.apply(_insert([(5.0, 1), (6.0, 2)]), 0.0)
    sched.apply(pus.ScheduleControl(pus.SCHEDULE_DISABLE), 1.0)
    assert sched.due(10.0) == [] and len(sched) == 2
    sched.apply(pus.ScheduleControl(pus.SCHEDULE_ENABLE), 10.0)
    assert [r.command.opcode for r in sched.due(5.5)] == [1]
    sched.apply(pus.ScheduleControl(pus.SCHEDULE_RESET), 11.0)
    assert len(sched) == 0 and sched.due(100.0) == []


def test_bad_inserts_change_nothing():
    sched = TimeBasedSchedule(capacity=3)
    sched.insert(_insert([(5.0, 1), (6.0, 2)]), 0.0)
    with pytest.raises(ValueError, match="do not fit"):
        sched.insert(_insert([(7.0, 3), (8.0, 4)]), 0.0)
    with pytest.raises(ValueError, match=r"activity 0: release time 1\.0 s is before now 2\.0 s"):
        sched.insert(_insert([(1.0, 3)]), 2.0)
    ping = pus.decode_tc_payload(
        11, 4, pus.encode_schedule_insert([(9.0, build_plain_tc(1, 0, 17, 1))])
    )
    with pytest.raises(ValueError, match="only TC\\[8,1\\]"):
        sched.insert(ping, 0.0)
    assert len(sched) == 2


def test_schedule_from_the_ground_through_the_acceptor():
    """An authenticated TC[11,4] accepted by the module releases its command at its time."""
    acceptor, sched = TelecommandAcceptor(1, KEY), TimeBasedSchedule()
    inner = build_plain_tc(1, 0, 8, 1, pus.encode_function(42, [("u8", 7)]))
    raw = build_tc(
        1, 0, 11, 4, pus.encode_schedule_insert([(30.0, inner)]), key=KEY, spi=1, sequence_number=1
    )
    result = acceptor.accept(raw, 10.0)
    assert isinstance(result, Accepted)
    sched.apply(result.command, 10.0)
    assert sched.due(29.999) == []
    (released,) = sched.due(30.0)
    assert released.command == pus.FunctionCall(42, [("u8", 7)], b"\x01\x07")
