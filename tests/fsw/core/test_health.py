"""Health: limit-checker persistence and actions, liveness and the watchdog kick."""

from __future__ import annotations

from typing import Any

import pytest

from fsw.core.executive import FlightCore
from fsw.core.modes import Mode
from fsw.core.scheduler import Message
from fsw.core.telemetry import TelemetrySpec, TlmType

S = 1_000_000_000


def test_watchpoint_persistence_fires_once_on_the_nth_new_sample() -> None:
    """battery voltage < 6.5 V with persistence 3: the action fires exactly on the third
    consecutive low *new* sample (re-reading a stale sample does not count), enters SAFE
    through the dispatcher once, resets on a good sample and re-arms."""
    core = FlightCore()
    # a telemetry channel for the test: registered like an app's would be
    from fsw.core.component import Component

    class Battery(Component):
        NAME = "battery"
        ID = 0x20
        VOLTAGE = TelemetrySpec(1, TlmType.F64, "V", "bus voltage")

    bat = core.add_component(Battery(core.services))
    core.health.load_tables(
        {
            "watchpoints": [
                {
                    "id": 1,
                    "channel": "battery.VOLTAGE",
                    "op": "<",
                    "threshold": 6.5,
                    "persistence": 3,
                },
            ],
            "actionpoints": [
                {
                    "id": 10,
                    "watchpoints": [1],
                    "message": "battery low",
                    "command": "modes.ENTER_SAFE",
                },
            ],
        }
    )
    core.modes.request(Mode.DEPLOYED)
    fired = []
    for v in (6.0, 6.1, 7.0, 6.0, 6.2):  # broken by 7.0: count restarts
        bat.set_tlm(Battery.VOLTAGE, v)
        core.health.check_limits()
        fired.append(core.health.fires)
    assert fired == [0, 0, 0, 0, 0] and core.modes.mode is Mode.DEPLOYED
    core.health.check_limits()  # no new sample: stale, not counted
    assert core.health.fires == 0
    bat.set_tlm(Battery.VOLTAGE, 6.3)  # third consecutive low sample
    core.health.check_limits()
    assert core.health.fires == 1 and core.modes.mode is Mode.SAFE
    bat.set_tlm(Battery.VOLTAGE, 6.0)  # still low: no second firing
    core.health.check_limits()
    assert core.health.fires == 1
    ap_events = [r for r in core.events.records() if r.name == "ACTION_FIRED"]
    assert len(ap_events) == 1 and "battery.VOLTAGE = 6.3 < 6.5 x3" in ap_events[0].text
    for v in (7.0, 6.0, 6.0, 6.0):  # clears, then trips again after 3: re-armed
        bat.set_tlm(Battery.VOLTAGE, v)
        core.health.check_limits()
    assert core.health.fires == 2


def test_limit_tables_are_validated_whole() -> None:
    """Unknown channel, unknown watchpoint or a command with bad arguments: rejected with
    the table entry and the reason."""
    core = FlightCore()
    with pytest.raises(ValueError, match=r"watchpoints\[0\] \(id 1\): channel = 'nope.X'"):
        core.health.load_tables(
            {"watchpoints": [{"id": 1, "channel": "nope.X", "op": "<", "threshold": 0}]}
        )
    wp = [{"id": 1, "channel": "modes.TRANSITIONS_COUNT", "op": ">", "threshold": 5}]
    with pytest.raises(ValueError, match=r"actionpoints\[0\] \(id 2\): no watchpoint \[9\]"):
        core.health.load_tables(
            {"watchpoints": wp, "actionpoints": [{"id": 2, "watchpoints": [9], "message": "m"}]}
        )
    with pytest.raises(ValueError, match="argument 'mode' = 'WARP'"):
        core.health.load_tables(
            {
                "watchpoints": wp,
                "actionpoints": [
                    {
                        "id": 2,
                        "watchpoints": [1],
                        "message": "m",
                        "command": "modes.SET_MODE",
                        "args": {"mode": "WARP"},
                    },
                ],
            }
        )


def test_watchdog_kicked_only_while_critical_tasks_run() -> None:
    """With a healthy critical task the software watchdog is kicked every period and never
    expires; once the critical task faults (no restart) the kicks stop, WATCHDOG_WITHHELD
    names it, and the watchdog expires after its timeout (3 s). Periods close at 1, 2, 3,
    4 s (kicked); the task faults at 5.0 s, before the health task runs in that frame, so
    the 5 s period is withheld; last kick 4 s -> expired from the first frame after 7 s."""
    core = FlightCore()
    calls = [0]

    def attitude() -> None:
        calls[0] += 1
        if core.scheduler.frame_t_ns >= 5 * S:
            raise RuntimeError("estimator diverged")

    core.scheduler.add_task("attitude", attitude, "fast", critical=True)
    core.start()
    clock = core.clock
    expired_at = None
    while core.scheduler.next_frame_ns < 12 * S:
        clock.advance_to(core.scheduler.next_frame_ns)  # type: ignore[attr-defined]
        core.run_frame()
        assert core.watchdog is not None
        if expired_at is None and core.watchdog.expired():
            expired_at = clock.now_ns()
    assert core.health.kicks == 4 and core.watchdog.last_kick_ns == 4 * S
    assert core.scheduler.tasks["attitude"].state == 1  # FAULTED
    withheld = [r for r in core.events.records() if r.name == "WATCHDOG_WITHHELD"]
    assert len(withheld) == 1 and "attitude" in withheld[0].text
    assert expired_at == 7 * S + 20_000_000


def test_hung_critical_task_stops_the_kick() -> None:
    """A critical generator task stuck waiting for a message that never comes has no
    activations: the period ends without a kick."""
    core = FlightCore()
    topic = core.bus.topic("never", int)
    sub = core.bus.subscribe(topic)

    def stuck() -> Any:
        while True:
            yield Message(sub)

    core.scheduler.add_task("stuck", stuck, "fast", critical=True)
    core.start()
    core.run(until_ns=3 * S)
    assert core.health.kicks == 0 and core.health.withheld >= 1
    assert core.health.liveness()["stuck"] is False
