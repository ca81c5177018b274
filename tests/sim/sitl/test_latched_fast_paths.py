"""The latched-phase fast paths give the general paths' exact floats.

References: the general code the fast paths stand in for, run side by side on twin
plants: ``SitlPlant._actuation`` + Δv + the general rigid step (what ``step_frame`` did for a
latched plant) against ``_step_latched``; each ``WheelEmulator.advance`` in turn against
``WheelBank.advance``. Compared bit for bit: the SITL's determinism and telemetry hash
rest on it.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.devices.wheel import WheelBank, WheelEmulator
from sim.sitl.config import SitlConfig
from sim.sitl.rigid import assembly_loads
from sim.sitl.runner import SitlRun


@pytest.fixture(scope="module")
def latched_run() -> SitlRun:
    run = SitlRun(SitlConfig(start="latched", max_s=0.2, plots=False), None, progress=False)
    run.run()
    return run


def _twin(plant):
    """A copy of the plant's latched state (rigid body, inputs, Δv); the compiled scene
    and the environment (read only here) shared."""
    twin = copy.copy(plant)
    twin.rigid = copy.deepcopy(plant.rigid)
    twin.inputs = copy.deepcopy(plant.inputs)
    twin.delta_v_mps = plant.delta_v_mps.copy()
    twin._latched_bufs = None
    twin._cache, twin._cache_t = {}, -1.0  # its own pose cache
    return twin


def _general_step(plant, dt_s: float) -> None:
    """``step_frame`` of a latched plant before the fast path (the general code)."""
    F, tau, tw = plant._actuation()
    plant.delta_v_mps += np.abs(F[:, 0]) / plant.module_mass * dt_s
    rg = plant.rigid
    m_B = np.array([u.dipole_B for u in plant.inputs])
    F_T, tau_T, tau_I = assembly_loads(
        rg.R_IT(), rg.R_TB, rg.p_T, rg.c_T, F, tau, m_B, plant.env.b_I_t(plant.t_s)
    )
    n = max(1, math.ceil(dt_s / plant.p.rigid_dt_s - 1e-9))
    rg.step(n, dt_s / n, F_T, tau_T, tau_I, tw)
    plant.t_s += dt_s


def _state(plant) -> list[bytes]:
    rg = plant.rigid
    return [a.tobytes() for a in (rg.q, rg.H, rg.hw, rg.X, rg.V, plant.delta_v_mps)] + [
        np.float64(plant.t_s).tobytes()
    ]


finite = st.floats(-0.5, 0.5, allow_nan=False)
thrust4 = st.lists(st.one_of(st.just(0.0), st.floats(0.0, 0.2)), min_size=4, max_size=4)


@settings(max_examples=40, deadline=None)
@given(
    thrusts=st.lists(
        st.lists(st.one_of(st.just([0.0] * 4), thrust4), min_size=3, max_size=3),
        min_size=1,
        max_size=5,
    ),
    torques=st.lists(st.lists(finite, min_size=3, max_size=3), min_size=3, max_size=3),
    dipoles=st.lists(st.lists(finite, min_size=3, max_size=3), min_size=3, max_size=3),
)
def test_latched_step_equals_the_general_step(latched_run, thrusts, torques, dipoles):
    """Any thrust (none, the usual case, included) changing from frame to frame (idle,
    firing, idle again: the idle rows are rewritten only after a firing), wheel torque and
    dipole: the state after each fast step is the general step's, byte for byte."""
    fast = _twin(latched_run.plant)
    slow = _twin(latched_run.plant)
    for p in (fast, slow):
        for u, tw, m in zip(p.inputs, torques, dipoles, strict=True):
            u.wheel_torque[:] = tw
            u.dipole_B[:] = m
    for frame_thrusts in thrusts:
        for p in (fast, slow):
            for u, f in zip(p.inputs, frame_thrusts, strict=True):
                u.nozzle_thrust[:] = f
        fast.step_frame(0.02)
        _general_step(slow, 0.02)
        assert _state(fast) == _state(slow)


def test_wheel_bank_equals_each_wheel_in_turn(latched_run):
    """Speed and torque modes, a limit reached and a stuck axis: the bank writes the
    torques (and controller states) each ``WheelEmulator.advance`` writes."""
    plant = latched_run.plant
    for stuck in (set(), {1}):
        twins = [_twin(plant) for _ in range(2)]
        results = []
        for i, p in enumerate(twins):
            view = p.view(0)
            view.u.stuck_axes = set(stuck)
            wheels = [WheelEmulator(view, a) for a in range(3)]
            wheels[0].ctrl.mode, wheels[0].ctrl.speed_set = 1, 300.0
            wheels[1].ctrl.mode, wheels[1].ctrl.torque_set = 2, -1e-3
            wheels[2].ctrl.mode, wheels[2].ctrl.torque_set = 2, 5.0  # clipped: limited
            p.rigid.hw[0] = [1e-4, -2e-5, 3e-6]
            bank = WheelBank(wheels)
            out = []
            for _ in range(3):
                p.t_s += 0.02
                if i == 0:
                    bank.advance()
                else:
                    for w in wheels:
                        w.advance()
                out.append(view.u.wheel_torque.tobytes())
                out.append(repr([(w.ctrl.motor_torque_nm, w.ctrl.torque_limited,
                                  w.ctrl.speed_limited, w._t) for w in wheels]))  # fmt: skip
            results.append(out)
        assert results[0] == results[1]


def test_wheel_bank_refuses_wheels_on_different_plants(latched_run):
    """One bank, one plant: wheels of two modules are refused with the count."""
    p = latched_run.plant
    with pytest.raises(ValueError, match="2 plants"):
        WheelBank([WheelEmulator(p.view(0), 0), WheelEmulator(p.view(1), 1)])


def test_camera_cache_gives_the_direct_computation(latched_run):
    """``ModuleView._camera`` (cached per plant time) gives ``target_in_camera`` of the
    current poses bit for bit, follows a plant step, and hands out copies."""
    from scipy.spatial.transform import Rotation

    from sim.devices.plant import target_in_camera

    plant = _twin(latched_run.plant)
    view = plant.view(1)

    def direct():
        r_B, R_IB = plant.module_pose(1)
        tr, tq = plant.target_pose_I()
        return target_in_camera(plant.model.vertices, tr, tq, r_B,
                                Rotation.from_matrix(R_IB).as_quat())  # fmt: skip

    for _ in range(2):
        got = view._camera()
        for a, b in zip(got, direct(), strict=True):
            assert a.tobytes() == b.tobytes()
        got[0][:] = 0.0  # a caller's change does not reach the cache
        assert view._camera()[0].tobytes() == direct()[0].tobytes()
        plant.step_frame(0.02)
