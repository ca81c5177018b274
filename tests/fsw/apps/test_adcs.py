"""ADCS against closed forms on a rigid-body model (isotropic inertia, fixed field in I)."""

from __future__ import annotations

import itertools
import math

import numpy as np

from fsw.apps import quat
from fsw.apps.adcs import Adcs, AdcsMode
from fsw.core.executive import FlightCore
from tests.fsw.apps.fakes import FakeImu, FakeMtq, FakeWheel

J = 1.3 * 0.1**2 / 6.0  # 1U cube, uniform: m a² / 6, kg·m²
B_I = np.array([4.0e-5, 0.0, 0.0])  # tesla, fixed in I over the test
DT_CTRL = 0.1  # ADCS step (the 10 Hz rate group)
SUB = 10  # plant substeps per control step


class Body:
    """Rigid body: J ω̇ = τ (isotropic J, so no gyroscopic term); q̇ = ½ q ⊗ ω."""

    def __init__(self, w: np.ndarray, q: np.ndarray = quat.IDENTITY) -> None:
        self.w = np.asarray(w, dtype=float).copy()
        self.q = q.copy()

    def b_B(self) -> np.ndarray:
        return quat.rotate(quat.conj(self.q), B_I)

    def advance(self, torque_fn, dt: float) -> None:
        h = dt / SUB
        for _ in range(SUB):
            self.w = self.w + torque_fn(self) / J * h
            self.q = quat.normalize(quat.mul(self.q, quat.from_rotvec(self.w * h)))


def make(body: Body, wheels: bool = True, **params: float):
    core = FlightCore({"module_id": 1})
    imu = FakeImu(lambda: (body.w, body.b_B()), lambda: core.clock.now_ns() * 1e-9)
    mtq = FakeMtq()
    ws = [FakeWheel() for _ in range(3)] if wheels else []
    adcs = core.add_component(Adcs(core, imu, ws, mtq))
    for name, value in params.items():
        core.parameters.set(f"adcs.{name}", value)
    return core, adcs, mtq, ws


def run(core, adcs, body, torque_fn, seconds: float) -> None:
    for _ in range(round(seconds / DT_CTRL)):
        adcs.step()
        body.advance(torque_fn, DT_CTRL)
        core.clock.advance(round(DT_CTRL * 1e9))


def test_bdot_decays_rate_as_closed_form() -> None:
    """Reference: for ω ⊥ b and isotropic J, B-dot m = k ω×b gives τ = −k|b|²ω, so
    |ω(t)| = |ω0| exp(−k|b|²t/J) (continuous law; the 10 Hz sample-and-hold is within 2 %)."""
    body = Body([0.0, 0.0, 0.05])  # spin about z, field along x: ω ⊥ b throughout
    core, adcs, mtq, _ = make(body, wheels=False)
    adcs.set_adcs_mode(adcs.COMMANDS["SET_ADCS_MODE"].args(mode="DETUMBLE"))
    k = adcs.param(Adcs.BDOT_GAIN)

    def torque(b: Body) -> np.ndarray:
        return np.cross(mtq.dipole, b.b_B())

    energy = [0.5 * J * body.w @ body.w]
    for _ in range(6):
        run(core, adcs, body, torque, 5.0)
        energy.append(0.5 * J * body.w @ body.w)
    expected = 0.05 * math.exp(-k * (B_I @ B_I) * 30.0 / J)
    assert abs(np.linalg.norm(body.w) - expected) / expected < 0.02
    assert all(b < a for a, b in itertools.pairwise(energy))  # only removes energy
    assert adcs.mode is AdcsMode.DETUMBLE


def test_pointing_converges_and_estimate_tracks_truth() -> None:
    """PD on the quaternion error: a 0.4 rad step settles (ωn = √(Kp/J) ≈ 0.48 rad/s,
    ζ ≈ 0.72, settling ≈ 4/(ζωn) ≈ 12 s) to < 1 mrad within 60 s; the complementary
    filter's estimate stays within 2 mrad of the true attitude (exact gyro, fixed field)."""
    body = Body([0.0, 0.0, 0.0])
    core, adcs, mtq, wheels = make(body)
    adcs.set_adcs_mode(adcs.COMMANDS["SET_ADCS_MODE"].args(mode="POINT"))
    adcs.step()  # enters POINT, initialises the filter at q = 1 (= truth)
    target = quat.from_rotvec(np.array([0.2, -0.3, 0.2]))
    args = adcs.COMMANDS["SET_TARGET"].args(qx=target[0], qy=target[1], qz=target[2], qw=target[3])
    adcs.set_target(args)

    def torque(b: Body) -> np.ndarray:
        return -np.array([w.torque for w in wheels]) + np.cross(mtq.dipole, b.b_B())

    run(core, adcs, body, torque, 60.0)
    assert quat.error_angle(body.q, target) < 1e-3
    assert quat.error_angle(adcs.q_IB, body.q) < 2e-3
    assert np.linalg.norm(body.w) < 1e-3


def test_momentum_dump_torque_opposes_wheel_momentum() -> None:
    """m = k (h×b)/|b|² gives m×b = −k h⊥: the external torque drains the wheels."""
    body = Body([0.0, 0.0, 0.0])
    _core, adcs, *_ = make(body)
    h = np.array([1e-3, -2e-4, 5e-4])
    b = body.b_B()
    m = adcs.dump_dipole(h, b)
    tau = np.cross(m, b)
    h_perp = h - (h @ b) / (b @ b) * b
    np.testing.assert_allclose(tau, -adcs.param(Adcs.DUMP_GAIN) * h_perp, rtol=1e-12, atol=1e-18)


def test_wheel_saturation_event_then_magnetic_fallback() -> None:
    """A wheel at its speed limit raises WHEEL_SATURATED once; still saturated after
    SAT_TIMEOUT_S the ADCS falls back to B-dot with the wheels idle (WHEELS_FALLBACK)."""
    body = Body([0.0, 0.0, 0.0])
    core, adcs, _mtq, wheels = make(body, SAT_TIMEOUT_S=3.0)
    adcs.set_adcs_mode(adcs.COMMANDS["SET_ADCS_MODE"].args(mode="POINT"))
    wheels[1].speed, wheels[1].speed_limited = 590.0, True
    run(core, adcs, body, lambda b: np.zeros(3), 5.0)
    names = core.events.names()
    assert names.count("adcs.WHEEL_SATURATED") == 1
    assert "adcs.WHEELS_FALLBACK" in names
    assert adcs.mode is AdcsMode.DETUMBLE and adcs.wheels_failed
    assert all(w.torque == 0.0 for w in wheels)
    assert adcs.reset_wheels(adcs.COMMANDS["RESET_WHEELS"].args()) == "wheels enabled"


def _hold_with_bias(vision: bool) -> float:
    """Latched (HOLD), truly at rest; the gyro has a 1 mrad/s bias about x — along the
    field, so the magnetometer cannot see that drift. Returns the final estimate error."""
    from fsw.apps.mapping import POSE_TOPIC
    from hal.devices.vision import PoseReading

    body = Body([0.0, 0.0, 0.0])
    core = FlightCore({"module_id": 1})
    bias = np.array([1e-3, 0.0, 0.0])
    imu = FakeImu(lambda: (bias, body.b_B()), lambda: core.clock.now_ns() * 1e-9)
    adcs = core.add_component(Adcs(core, imu, [FakeWheel() for _ in range(3)], FakeMtq()))
    adcs.set_adcs_mode(adcs.COMMANDS["SET_ADCS_MODE"].args(mode="HOLD"))
    topic = core.bus.topic(POSE_TOPIC, PoseReading)
    q_CT = quat.from_rotvec(np.array([0.1, 0.2, -0.3]))  # target fixed relative to the body
    for _ in range(100):
        if vision:
            pose = PoseReading(
                t_s=0.0, r_C_m=np.array([0.0, 0.0, 0.8]), q_CT=q_CT, quality=1.0, target_seen=True
            )
            core.bus.publish(topic, pose)
        adcs.step()
        core.clock.advance(1_000_000_000)
    return quat.error_angle(adcs.q_IB, body.q)


def test_vision_bounds_the_drift_while_latched() -> None:
    """Reference: without vision the unobservable gyro bias integrates to θ = b·t
    (≈ 0.1 rad after 100 s, the magnetometer does not help about b); with the latched
    vision correction (q_IT frozen at the first pose) the error stays below 0.02 rad."""
    drift = _hold_with_bias(vision=False)
    assert abs(drift - 1e-3 * 99) < 0.01
    assert _hold_with_bias(vision=True) < 0.02


def test_target_spin_is_detumbled_a_tip_off_tumble_is_not() -> None:
    """DETUMBLED (DEPLOYED's exit) with the default DETUMBLED_RADPS: a module turning with
    the spinning reference target (SPEC.md §3.5, ω = [1, 0.5, 0.2] °/s, |ω| = 0.0199
    rad/s) counts as detumbled; a 5 °/s tip-off tumble does not (one DEPLOYED step: the
    gyro rate before any torque acts)."""
    from fsw.core.modes import Mode
    from tests.fsw.apps.fakes import force_mode

    for w_deg, expected in (([1.0, 0.5, 0.2], True), ([5.0, 0.0, 0.0], False)):
        body = Body(np.radians(w_deg))
        core, adcs, _, _ = make(body)
        force_mode(core, Mode.DEPLOYED)
        adcs.step()
        assert core.telemetry.channel("adcs.DETUMBLED").value is expected
