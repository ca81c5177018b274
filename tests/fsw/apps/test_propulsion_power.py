"""Propulsion budget (Tsiolkovsky) and power load shedding."""

from __future__ import annotations

import math

import pytest

from fsw.apps.power import Power
from fsw.apps.propulsion import ALL_NOZZLES, G0, TENSION_TOPIC, Propulsion
from fsw.core.executive import FlightCore
from fsw.core.modes import Mode
from tests.fsw.apps.fakes import FakeBattery, FakeNozzle, force_mode

#: SPEC.md §2: Δv = g0 Isp ln(m0/mf), m0 = 1.3 kg, mf = 1.24 kg, Isp = 0.6 s (≈ 0.28 m/s)
DV_LIMIT = 9.80665 * 0.6 * math.log(1.3 / 1.24)


def make_prop() -> tuple[FlightCore, Propulsion, FakeNozzle]:
    core = FlightCore({"module_id": 1})
    nozzle = FakeNozzle()
    return core, core.add_component(Propulsion(core, nozzle)), nozzle


def test_budget_is_the_tsiolkovsky_limit() -> None:
    """Reference: SPEC.md §2's formula, computed here independently (≈ 0.2784 m/s)."""
    _, prop, _ = make_prop()
    assert prop.dv_remaining() == pytest.approx(DV_LIMIT, rel=1e-12)
    assert 0.27 < DV_LIMIT < 0.29


def test_dv_just_below_the_limit_is_paid_and_empties_the_tank() -> None:
    """A Δv of (1 − 1e-9)·limit is accepted: one pulse of all four nozzles of
    dm·g0·Isp/0.5 N ≈ 0.706 s on the chip's 0.1 ms grid, leaving less propellant than one
    0.1 ms quantum burns (0.5 N · 1e-4 s / (g0 Isp) ≈ 8.5 µg)."""
    core, prop, nozzle = make_prop()
    r = core.command("propulsion.DELTA_V", {"dv_mps": DV_LIMIT * (1 - 1e-9)})
    assert r.ok, r.message
    ((mask, pulse),) = nozzle.fired
    assert mask == ALL_NOZZLES
    assert pulse == pytest.approx(0.06 * G0 * 0.6 / 0.5, abs=1e-4)
    quantum_kg = 0.5 * 1e-4 / (G0 * 0.6)
    assert 0.0 <= prop.propellant_left_kg() < quantum_kg
    assert prop.dv_used == pytest.approx(DV_LIMIT, rel=5e-4)


def test_dv_just_above_the_limit_is_refused_and_nothing_fires() -> None:
    """(1 + 1e-9)·limit cannot be paid: the command fails in execution, a BUDGET_REFUSED
    event names the propellant needed, the chip is never commanded, the budget unchanged."""
    core, prop, nozzle = make_prop()
    r = core.command("propulsion.DELTA_V", {"dv_mps": DV_LIMIT * (1 + 1e-9)})
    assert not r.ok and r.failed_at == "execution"
    assert "propulsion.BUDGET_REFUSED" in core.events.names()
    assert nozzle.fired == [] and prop.used_kg == 0.0
    assert core.telemetry.channel("propulsion.REFUSED").value == 1


def test_pulse_refused_when_propellant_is_gone() -> None:
    """After the tank is emptied, even the shortest pulse is refused."""
    core, _prop, nozzle = make_prop()
    assert core.command("propulsion.DELTA_V", {"dv_mps": DV_LIMIT * (1 - 1e-12)}).ok
    r = core.command("propulsion.FIRE_PULSE", {"mask": 1, "pulse_s": 0.001})
    assert not r.ok and len(nozzle.fired) == 1


def test_tension_keeping_fires_only_when_slack_in_separation() -> None:
    """Below TAUT_TENSION_N in SEPARATION the app pulses all nozzles (away from the
    tether); taut, or in another phase, it does not fire."""
    core, prop, nozzle = make_prop()
    topic = core.bus.topic(TENSION_TOPIC, float)
    core.bus.publish(topic, 0.0)
    prop.step()  # STOWED: no firing
    assert nozzle.fired == []
    force_mode(core, Mode.SEPARATION)
    core.bus.publish(topic, 0.01)
    prop.step()
    assert nozzle.fired == [(ALL_NOZZLES, prop.param(Propulsion.TENSION_PULSE_S))]
    core.clock.advance(100_000_000)
    core.bus.publish(topic, 0.2)
    prop.step()
    assert len(nozzle.fired) == 1


def make_power(**params: float) -> tuple[FlightCore, Power, FakeBattery]:
    core = FlightCore({"module_id": 1})
    bat = FakeBattery()
    power = core.add_component(Power(core, bat))
    for k, v in params.items():
        core.parameters.set(f"power.{k}", v)
    return core, power, bat


def test_load_shedding_follows_the_priority_order_and_restores_in_reverse() -> None:
    """Defaults: thresholds 0.40 (7), 0.35 (2), 0.30 (3), 0.25 (4), 0.20 (5); falling SoC
    sheds 7, 2, 3, 4, 5 in that order; rising past threshold + 0.05 restores 5, 4, 3, 2, 7."""
    core, power, bat = make_power(SAFE_SOC=0.0)
    for soc in (0.5, 0.38, 0.33, 0.28, 0.22, 0.18, 0.5):
        bat.soc = soc
        core.clock.advance(1_000_000_000)
        power.step()
    offs = [i for i, on in bat.log if not on]
    ons = [i for i, on in bat.log if on]
    assert offs == [7, 2, 3, 4, 5]
    assert ons == [5, 4, 3, 2, 7]
    assert bat.switches[0] and bat.switches[1] and bat.switches[6]  # never shed


def test_safe_on_low_battery() -> None:
    """SoC below SAFE_SOC (0.15) puts the module in SAFE with LOW_BATTERY, once."""
    core, power, bat = make_power()
    force_mode(core, Mode.APPROACH)
    bat.soc = 0.12
    for _ in range(3):
        core.clock.advance(1_000_000_000)
        power.step()
    assert core.modes.mode is Mode.SAFE
    assert core.events.names().count("power.LOW_BATTERY") == 1
