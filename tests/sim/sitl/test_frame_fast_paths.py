"""The per-frame fast paths of the SITL loop give exactly what the general paths give.

References: the plain expressions the fast paths replace (Σ r_i × (f_i, 0, 0) by dot
products, ``wheel_momentum(k)[axis] / J``, the thruster model's own ``preview``), compared
as exact floats (sign of zero included) — the end-to-end determinism and telemetry hashes
rest on it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.devices.models.thruster import ThrusterModel, ThrusterParams
from sim.devices.nozzle import NozzleEmulator
from sim.devices.plant import StandalonePlant
from sim.physics.compile import compile_scene
from sim.scenes.loader import load_scene
from sim.sitl.plant import PlantParams, SitlPlant


@pytest.fixture(scope="module")
def plant() -> SitlPlant:
    scene = load_scene("capture-spin", {"seed": 0})
    model, state = compile_scene(scene)
    return SitlPlant(model, state, PlantParams(), coast_s=2.0)


def _same(a: float, b: float) -> bool:
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


thrust4 = st.lists(
    st.one_of(st.just(0.0), st.floats(0.0, 0.2, allow_nan=False)), min_size=4, max_size=4
)


@settings(max_examples=60, deadline=None)
@given(st.lists(thrust4, min_size=3, max_size=3))
def test_actuation_equals_the_plain_lever_arm_sums(plant: SitlPlant, thrusts) -> None:
    """For any nozzle thrusts (all zero, the idle fast path, included) the body force and
    torque are F_x = Σ f_i, τ_y = Σ z_i f_i, τ_z = −Σ y_i f_i as the general expressions
    compute them, bit for bit."""
    ny, nz = plant.nozzle_r_B[:, 1], plant.nozzle_r_B[:, 2]
    for u, f in zip(plant.inputs, thrusts, strict=True):
        u.nozzle_thrust[:] = f
    try:
        F, tau, _ = plant._actuation()
    finally:
        for u in plant.inputs:
            u.nozzle_thrust[:] = 0.0
    for k, f in enumerate(thrusts):
        fa = np.array(f)
        assert _same(F[k, 0], float(fa.sum()))
        assert _same(tau[k, 1], float(nz @ fa))
        assert _same(tau[k, 2], -float(ny @ fa))
        assert F[k, 1] == F[k, 2] == tau[k, 0] == 0.0


def test_wheel_speed_is_the_momentum_over_the_wheel_inertia() -> None:
    """``ModuleView.wheel_speed_radps`` (read in place) equals the copied momentum
    ``wheel_momentum(k)[axis]`` over J for every module and axis, latched, with the wheels
    spinning and the loop running."""
    from sim.sitl.config import SitlConfig
    from sim.sitl.runner import SitlRun

    run = SitlRun(SitlConfig(start="latched", max_s=1.0, plots=False), None, progress=False)
    p = run.plant
    J = p.p.wheel_inertia_kgm2
    assert p.rigid is not None
    p.rigid.hw[:] = np.linspace(-3e-4, 5e-4, 9).reshape(3, 3)  # spun-up wheels
    seen = 0.0
    for _ in range(5):
        run._frame()
        for k in range(3):
            view = p.view(k)
            for axis in range(3):
                w = view.wheel_speed_radps(axis)
                assert w == float(p.wheel_momentum(k)[axis] / J)
                seen = max(seen, abs(w))
    assert seen > 0.0  # the wheels really spin


def test_idle_nozzle_holds_what_preview_gives() -> None:
    """Lock-step prepare / step / advance over idle frames, a pulse that ends inside a
    frame, and idle again: the thrust and flow the plant holds each frame are those of an
    independent model's ``preview`` (the mean over the step), and the total impulse is the
    pulse's F·t; the zero hold is written once per idle stretch, not every frame."""
    dt = 0.02
    plant = StandalonePlant(mass_kg=1.3)
    emu = NozzleEmulator(plant, ThrusterParams(t_environment_k=313.15))
    ref = ThrusterModel(ThrusterParams(t_environment_k=313.15))
    calls = []
    orig = plant.apply_thrust
    plant.apply_thrust = lambda f, m: (calls.append(plant.t), orig(f, m))[1]  # type: ignore
    impulse = 0.0
    for i in range(40):
        if i == 10:
            for m in (emu.model, ref):
                m.fire(plant.t, 0b1111, 0.05)  # ends 10 ms into the third frame
        emu.prepare(dt)
        want, mdot, _ = ref.preview(plant.t, dt)
        assert np.array_equal(plant.nozzle_thrust_n, want) and plant.mass_flow_kg_s == mdot
        impulse += float(plant.nozzle_thrust_n.sum()) * dt
        ref.step(plant.t, dt)
        plant.advance(dt)
        emu.advance()
    assert impulse == pytest.approx(0.5 * 0.05, rel=1e-9)
    assert len(calls) < 12  # about one write per change, not 2 per frame (80)


def test_wheel_speed_in_coast_reads_the_coast_momenta(plant: SitlPlant) -> None:
    """Coast phase: the in-place read equals ``wheel_momentum(k)[axis] / J`` too."""
    assert plant.coast is not None
    J = plant.p.wheel_inertia_kgm2
    saved = [a.hw[0].copy() for a in plant.coast]
    try:
        for k, a in enumerate(plant.coast):
            a.hw[0][:] = [1e-4 * (k + 1), -2e-4, 3e-5]
        for k in range(3):
            for axis in range(3):
                w = plant.view(k).wheel_speed_radps(axis)
                assert w == float(plant.wheel_momentum(k)[axis] / J) and w != 0.0
    finally:
        for a, h in zip(plant.coast, saved, strict=True):
            a.hw[0][:] = h


@settings(max_examples=60, deadline=None)
@given(
    dts=st.lists(st.sampled_from([0.02, 0.01, 0.005, 0.0, 0.031]), min_size=1, max_size=30),
    t_env=st.floats(250.0, 330.0),
    heater=st.booleans(),
    setpoint=st.floats(280.0, 320.0),
    pulse=st.one_of(st.none(), st.tuples(st.integers(0, 20), st.floats(0.001, 0.2))),
    propellant=st.sampled_from([0.060, 1e-6, 0.0]),
)
def test_idle_nozzle_step_equals_the_model_step(dts, t_env, heater, setpoint, pulse, propellant):
    """``NozzleEmulator.step`` on an idle chip (pulse over, or no propellant) runs the
    thermal part only and writes nothing while zero is held. Reference: the general step
    — ``ThrusterModel.step`` then ``_push`` — on a twin emulator: the same temperature,
    heater state, propellant, impulse (exact floats) and the same held thrust and flow."""
    params = ThrusterParams(t_environment_k=t_env, propellant_kg=propellant)
    emus = []
    for _ in range(2):
        plant = StandalonePlant(mass_kg=1.3)
        emu = NozzleEmulator(plant, params)
        emu.model.heater_enabled = heater
        emu.model.heater_setpoint_k = setpoint
        emus.append(emu)
    fast, slow = emus
    t = 0.0
    for i, dt in enumerate(dts):
        if pulse is not None and i == pulse[0]:
            for e in emus:
                e.model.fire(t, 0b0101, pulse[1])
        fast.step(t, dt)
        slow.model.step(t, dt)
        slow._push(t + dt)
        t += dt
        a, b = fast.model, slow.model
        assert (a.temperature_k, a.heater_on, a.propellant_kg, a.impulse_ns) == (
            b.temperature_k, b.heater_on, b.propellant_kg, b.impulse_ns)  # fmt: skip
        assert np.array_equal(fast.plant.nozzle_thrust_n, slow.plant.nozzle_thrust_n)
        assert fast.plant.mass_flow_kg_s == slow.plant.mass_flow_kg_s
        assert fast._zero_held == slow._zero_held


@settings(max_examples=60, deadline=None)
@given(
    snap=st.dictionaries(
        st.sampled_from(["a.x", "mapping.COVERAGE", "b.coverage_faces", "c.Coverage", "d.y"]),
        st.one_of(
            st.none(),
            st.integers(-5, 5),
            st.floats(0, 1),
            st.text(max_size=3),
            st.booleans(),
            st.lists(st.integers(), max_size=2),
        ),
    )
)
def test_snapshot_coverage_equals_the_scan(snap) -> None:
    """``_snapshot_coverage`` (the names with "coverage" memoised per set of channels).
    Reference: the plain scan of every item in order (first name containing "coverage",
    case-insensitive, with an int/float value)."""
    from sim.sitl.runner import _snapshot_coverage

    want = next((float(v) for n, v in snap.items()
                 if "coverage" in n.lower() and isinstance(v, int | float)), None)  # fmt: skip
    for _ in range(2):  # the first call fills the memo, the second reads it
        got = _snapshot_coverage(snap)
        assert got == want and type(got) is type(want)


@settings(max_examples=40, deadline=None)
@given(
    dts=st.lists(st.sampled_from([0.02, 0.01, 0.0, 0.031]), min_size=1, max_size=30),
    heater=st.booleans(),
    pulse=st.one_of(st.none(), st.tuples(st.integers(0, 20), st.floats(0.001, 0.2))),
    propellant=st.sampled_from([0.060, 1e-6, 0.0]),
)
def test_nozzle_advance_equals_the_emulator_advance(dts, heater, pulse, propellant):
    """``NozzleEmulator.advance`` (``step``'s idle path in line). Reference: the base
    ``Emulator.advance`` (plant time read, ``step`` over the elapsed time when it is > 0)
    on a twin over a plant that moves by ``dt`` each frame, pulses and all: the same
    model state and the same thrust and flow held in the plant."""
    from sim.devices.base import Emulator

    params = ThrusterParams(propellant_kg=propellant)
    plants = [StandalonePlant(mass_kg=1.3) for _ in range(2)]
    fast, slow = (NozzleEmulator(p, params) for p in plants)
    for e in (fast, slow):
        e.model.heater_enabled = heater
    for i, dt in enumerate(dts):
        if pulse is not None and i == pulse[0]:
            for e, p in ((fast, plants[0]), (slow, plants[1])):
                e.model.fire(p.t, 0b0011, pulse[1])
        for p in plants:
            p.advance(dt)
        fast.advance()
        Emulator.advance(slow)
        a, b = fast.model, slow.model
        assert (a.temperature_k, a.heater_on, a.propellant_kg, a.impulse_ns, fast._t) == (
            b.temperature_k, b.heater_on, b.propellant_kg, b.impulse_ns, slow._t)  # fmt: skip
        assert np.array_equal(plants[0].nozzle_thrust_n, plants[1].nozzle_thrust_n)
        assert plants[0].mass_flow_kg_s == plants[1].mass_flow_kg_s
