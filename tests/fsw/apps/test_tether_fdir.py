"""Tether FDIR from the load pin (``fsw.apps.tether_fdir``) and the sequencer's response."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from fsw.apps.propulsion import Propulsion
from fsw.apps.tether_fdir import TetherMonitor, TetherState
from fsw.core.modes import Mode
from tests.fsw.apps.fakes import force_mode
from tests.fsw.apps.test_capture_swarm import Rig


def test_taut_answers_never_alarm_and_each_fault_is_named() -> None:
    """Healthy: 1,000 pulses answered at 0.5 N with quiet samples between stay OK. Break:
    the first pulse answered with nothing. Slack: three partial answers in a row (two,
    then a taut one, reset the count). Over-tension: two samples in a row at the limit, in
    any phase; the reference capture's pin history (one full-scale sample) is not."""
    m = TetherMonitor()
    for _ in range(1000):
        assert m.sample(0.5, True, True) is TetherState.OK
        assert m.sample(0.0, False, True) is TetherState.OK
    assert m.sample(0.0, True, True) is TetherState.BROKEN and "break" in m.reason
    m = TetherMonitor()
    for t in (0.02, 0.03, 0.5, 0.02, 0.02):
        assert m.sample(t, True, True) is TetherState.OK
    assert m.sample(0.04, True, True) is TetherState.SLACK and "slack" in m.reason
    m = TetherMonitor()
    for t in (368.8, 358.4, 1000.0, 665.1, 278.7, 61.7, 1000.0, 899.0, 9.6):
        assert m.sample(t, False, False) is TetherState.OK
    assert m.sample(900.0, False, False) is TetherState.OK
    assert m.sample(1000.0, False, False) is TetherState.OVER_TENSION
    assert m.sample(0.0, True, True) is TetherState.OVER_TENSION  # the first fault stands


def test_no_pulse_or_not_taut_phase_says_nothing() -> None:
    """Zero between pulses, or after a pulse in a phase that does not keep the tether taut
    (SEPARATION spreading it, CAPTURE resting on the target), is no fault."""
    m = TetherMonitor()
    for _ in range(100):
        assert m.sample(0.0, False, True) is TetherState.OK
        assert m.sample(0.0, True, False) is TetherState.OK


@given(st.lists(st.tuples(st.floats(allow_nan=True, allow_infinity=True), st.booleans(),
                          st.booleans()), max_size=50))  # fmt: skip
def test_any_sample_stream_gives_a_state_and_a_reason(samples: list) -> None:
    """Garbage tensions (NaN, inf, negative) never raise; a fault always has a reason."""
    m = TetherMonitor()
    for t, pulsed, taut in samples:
        state = m.sample(t, pulsed, taut)
        assert isinstance(state, TetherState)
        assert (state is TetherState.OK) == (m.reason == "")


def _approach_rig() -> tuple[Rig, Propulsion]:
    r = Rig()
    prop = r.core.add_component(Propulsion(r.core, None))
    force_mode(r.core, Mode.APPROACH)
    r.tick(1)
    return r, prop


def test_a_pulse_unanswered_in_approach_is_a_break_and_safe() -> None:
    """APPROACH: pulses answered (0.5 N) keep the module flying; after the tether breaks
    the next pulse reads 0 N: SAFE with the reason in the mode change and TETHER_FAULT."""
    r, prop = _approach_rig()
    for _ in range(5):
        prop.firings += 1
        prop.set_tlm(Propulsion.FIRINGS, prop.firings)
        r.tether.tension_n = 0.5
        r.tick(1)
        r.tether.tension_n = 0.0
        r.tick(4)
    assert r.mode is Mode.APPROACH
    prop.firings += 1
    prop.set_tlm(Propulsion.FIRINGS, prop.firings)
    r.tick(1)
    assert r.mode is Mode.SAFE
    assert "capture.TETHER_FAULT" in r.core.events.names()
    assert r.core.telemetry.channel("capture.TETHER_STATE").value == "BROKEN"


def test_over_tension_goes_safe() -> None:
    """A held over-tension (two samples >= 900 N) from APPROACH: the first sample is a
    contact (CAPTURE), the second makes it over-tension: SAFE."""
    r, _ = _approach_rig()
    r.tether.tension_n = 950.0
    r.tick(1)
    assert r.mode is Mode.CAPTURE
    r.tick(1)
    assert r.mode is Mode.SAFE
    assert r.core.telemetry.channel("capture.TETHER_STATE").value == "OVER_TENSION"


def test_pulses_after_the_star_met_the_target_are_not_a_break() -> None:
    """A module that saw the contact spike before it entered APPROACH (it waited there for
    a lost peer) is wrapping round the target: its unanswered pulses are no break (SPEC.md
    §1: the loss of one module must not end the mission for the others)."""
    r = Rig()
    prop = r.core.add_component(Propulsion(r.core, None))
    force_mode(r.core, Mode.SEPARATION)
    r.tether.tension_n = 400.0  # the star strikes the target
    r.tick(1)
    r.tether.tension_n = 0.0
    r.tick(20)
    force_mode(r.core, Mode.APPROACH)
    for _ in range(5):
        prop.firings += 1
        prop.set_tlm(Propulsion.FIRINGS, prop.firings)
        r.tick(5)
    assert r.mode is not Mode.SAFE
    assert r.core.telemetry.channel("capture.TETHER_STATE").value != "BROKEN"
