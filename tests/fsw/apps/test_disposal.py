"""Disposal: two-step arm-and-inflate, arm expiry, pressure verification, beacon."""

from __future__ import annotations

from fsw.apps.disposal import Disposal
from fsw.core.executive import FlightCore
from fsw.core.modes import Mode
from hal.devices.valve import ValveState
from tests.fsw.apps.fakes import FakeLink, FakeValve, force_mode


def make() -> tuple[FlightCore, Disposal, FakeValve, FakeLink]:
    core = FlightCore({"module_id": 2})
    valve, link = FakeValve(), FakeLink()
    return core, core.add_component(Disposal(core, valve, link)), valve, link


def test_inflate_without_arm_is_refused_and_the_valve_stays_shut() -> None:
    """Step 2 without step 1: command fails, REFUSED event, valve never opened."""
    core, _disp, valve, _ = make()
    r = core.command("disposal.INFLATE", authority="link")
    assert not r.ok and "not armed" in r.message
    assert "open" not in valve.calls and valve.state is ValveState.CLOSED
    assert "disposal.REFUSED" in core.events.names()


def test_arm_then_inflate_within_window_opens_then_verifies_and_beacons() -> None:
    """ARM, INFLATE 5 s later (window 30 s): valve OPEN; pressure reaching MIN_PRESSURE_PA
    gives INFLATED and the beacon is switched on once."""
    core, disp, valve, link = make()
    assert core.command("disposal.ARM").ok
    core.clock.advance(5_000_000_000)
    assert core.command("disposal.INFLATE", authority="link").ok
    assert valve.state is ValveState.OPEN
    valve.pressure_pa = 0.01
    core.clock.advance(1_000_000_000)
    disp.step()
    assert not disp.verified
    valve.pressure_pa = 0.08
    core.clock.advance(1_000_000_000)
    disp.step()
    assert disp.verified and "disposal.INFLATED" in core.events.names()
    assert link.beacon is not None and link.beacon[0] and b"inflated=1" in link.beacon[2]


def test_arm_expires() -> None:
    """ARM, then nothing for longer than ARM_WINDOW_S: ARM_EXPIRED, the valve is disarmed,
    and INFLATE is refused."""
    core, disp, valve, _ = make()
    assert core.command("disposal.ARM").ok
    core.clock.advance(31_000_000_000)
    disp.step()
    assert "disposal.ARM_EXPIRED" in core.events.names()
    assert valve.state is ValveState.CLOSED and "disarm" in valve.calls
    assert not core.command("disposal.INFLATE", authority="link").ok
    assert "open" not in valve.calls


def test_automatic_two_steps_on_entering_disposal() -> None:
    """In DISPOSAL with AUTO: ARM, then INFLATE AUTO_DELAY_S later, both as commands."""
    core, disp, valve, _ = make()
    force_mode(core, Mode.DISPOSAL)
    for _ in range(4):
        disp.step()
        core.clock.advance(1_000_000_000)
    assert valve.calls[:2] == ["arm", "open"]
    names = core.events.names()
    assert names.index("disposal.ARMED_EVT") < names.index("disposal.VALVE_OPENED")


def test_commanded_entry_into_disposal_never_inflates() -> None:
    """Ground modes.SET_MODE steps to DISPOSAL (non-critical commands) do not fire the
    AUTO_INFLATE rule: the valve stays shut (the back door of the security review)."""
    from fsw.core.modes import SEQUENCE

    core, disp, valve, _ = make()
    for m in SEQUENCE[1 : SEQUENCE.index(Mode.DISPOSAL) + 1]:
        assert core.command("modes.SET_MODE", {"mode": m.value}).ok
    for _ in range(10):
        disp.step()
        core.clock.advance(1_000_000_000)
    assert core.modes.mode is Mode.DISPOSAL and "open" not in valve.calls


def test_the_rule_is_switched_only_by_its_critical_command() -> None:
    """SET_AUTO_INFLATE without authority (a sequence, FDIR, an app) is refused; over the
    link (armed) it switches the rule off, and the mission's own DISPOSAL entry then
    leaves the valve shut."""
    core, disp, valve, _ = make()
    r = core.command("disposal.SET_AUTO_INFLATE", {"enabled": False})
    assert not r.ok and "critical" in r.message and disp.auto_inflate
    bogus = core.command("disposal.INFLATE", authority="autonomy:NOT_A_RULE")
    assert not bogus.ok and "no declared autonomy rule" in bogus.message
    assert core.command("disposal.SET_AUTO_INFLATE", {"enabled": False}, authority="link").ok
    force_mode(core, Mode.DISPOSAL)
    for _ in range(6):
        disp.step()
        core.clock.advance(1_000_000_000)
    assert "open" not in valve.calls
