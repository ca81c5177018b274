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
