"""Stuck-wheel residual test (``fsw.apps.wheel_fdir``) and its use in the ADCS.

Reference wheel: ``J ω̇ = τ_motor − (c tanh(ω/ω_c) + b ω)`` integrated at 1 ms (explicit
Euler, the emulator's law of ``sim.devices.models.wheel``), its speed quantised to the
wire's 0.002 rad/s, the motor torque one 20 ms frame behind the command.
"""

from __future__ import annotations

import math

import numpy as np

from fsw.apps import quat
from fsw.apps.adcs import Adcs
from fsw.apps.wheel_fdir import WheelFdirParams, WheelResidualTest
from fsw.core.executive import FlightCore
from hal.devices.wheel import WheelMode, WheelTelemetry
from tests.fsw.apps.fakes import FakeImu, FakeMtq, FakeWheel

J_W = 2.9e-6
C_NM, B_NMS, WC = 1.0e-5, 1.0e-8, 0.1
Q = 0.002


class PhysWheel(FakeWheel):
    """A wheel whose speed follows the motor torque (or stays put once stuck)."""

    def __init__(self, clock, friction_nm: float = C_NM) -> None:
        super().__init__()
        self.clock = clock
        self.c = friction_nm
        self.stuck = False
        self._applied = 0.0  # the torque the motor applies (one frame late)

    def advance(self, dt_s: float, h_s: float = 1e-3) -> None:
        for _ in range(round(dt_s / h_s)):
            if self.stuck:
                continue
            fric = self.c * math.tanh(self.speed / WC) + B_NMS * self.speed
            self.speed += (self._applied - fric) / J_W * h_s
        self._applied = self.torque

    def read_telemetry(self) -> WheelTelemetry:
        return WheelTelemetry(
            t_s=self.clock(), speed_radps=round(self.speed / Q) * Q, current_a=0.0,
            torque_cmd_nm=self.torque, mode=self.mode,
        )  # fmt: skip


def _drive(test: WheelResidualTest, wheel: PhysWheel, torques: np.ndarray, t: list[float],
           stuck_at: int | None = None) -> int | None:  # fmt: skip
    """Torque ``torques[k]`` for 0.1 s each, a reading every 1 s; the reading index at
    which the test declares the wheel stuck (None: never)."""
    for k, tau in enumerate(torques):
        if stuck_at is not None and k == stuck_at:
            wheel.stuck = True
        wheel.set_torque_nm(float(tau))
        test.command(0, t[0], float(tau))
        wheel.advance(0.1)
        t[0] += 0.1
        if k % 10 == 9 and test.measure(0, t[0], wheel.read_telemetry().speed_radps):
            return k
    return None


def _profile(rng: np.random.Generator, n: int) -> np.ndarray:
    """A pointing loop's torque: a random walk within the motor's ±2 mN·m."""
    return np.clip(np.cumsum(rng.normal(0.0, 5e-5, n)), -2e-3, 2e-3)


def test_healthy_wheel_no_alarm_stuck_wheel_caught_in_two_readings() -> None:
    """Healthy: 2,000 readings of a random torque walk raise no alarm and stay below 1.5 σ
    (the friction model matches; quantisation and latency are inside σ). Stuck at 30 s with
    the same commands: declared at the second reading after it (n = 2 at 1 s)."""
    rng = np.random.default_rng(3)
    torques = _profile(rng, 20_000)
    t = [0.0]
    test, wheel = WheelResidualTest(), PhysWheel(lambda: t[0])
    assert _drive(test, wheel, torques, t) is None
    assert np.nanmax(np.abs(test.z)) < 1.5
    t = [0.0]
    test, wheel = WheelResidualTest(), PhysWheel(lambda: t[0])
    k = _drive(test, wheel, torques[:2000], t, stuck_at=300)
    assert k is not None and 300 < k <= 300 + 2 * 10 + 9


def test_a_wrong_friction_model_is_seen() -> None:
    """The check is sensitive: a wheel with 20× the assumed bearing friction (a dragging,
    not seized, bearing) fails the residual test under the same commands."""
    rng = np.random.default_rng(4)
    t = [0.0]
    test, wheel = WheelResidualTest(), PhysWheel(lambda: t[0], friction_nm=20 * C_NM)
    assert _drive(test, wheel, _profile(rng, 2000), t) is not None


def test_limited_samples_only_rebase() -> None:
    """A reading with the speed-limit flag (the motor torque is cut, not the command) is
    not held against the wheel."""
    test = WheelResidualTest(WheelFdirParams(count=1))
    test.command(0, 0.0, 2e-3)
    assert not test.measure(0, 0.0, 600.0)
    for k in range(1, 5):
        assert not test.measure(0, float(k), 600.0, limited=True)


def test_adcs_isolates_a_stuck_wheel_and_points_with_two_and_the_coils() -> None:
    """Pointing a 1U cube (closed-loop, the ADCS's own PD) at a 0.3 rad step; the y wheel
    seizes at 5 s. The ADCS isolates wheel 1 within 10 s (WHEEL_STUCK, idled, no further
    torque), keeps commanding wheels 0 and 2, and with the coils across the field (x)
    still brings the attitude within 0.05 rad of the target by 120 s."""
    jb = 1.3 * 0.1**2 / 6.0
    b_i = np.array([4.0e-5, 0.0, 0.0])
    core = FlightCore({"module_id": 1})
    now = lambda: core.clock.now_ns() * 1e-9  # noqa: E731
    w_b, q = np.zeros(3), quat.IDENTITY.copy()
    state = {"w": w_b, "q": q}
    imu = FakeImu(lambda: (state["w"], quat.rotate(quat.conj(state["q"]), b_i)), now)
    mtq = FakeMtq()
    wheels = [PhysWheel(now) for _ in range(3)]
    adcs = core.add_component(Adcs(core, imu, wheels, mtq))
    adcs.set_adcs_mode(adcs.COMMANDS["SET_ADCS_MODE"].args(mode="POINT"))
    adcs.step()
    target = quat.from_rotvec(np.array([0.1, 0.3, -0.1]))
    adcs.set_target(adcs.COMMANDS["SET_TARGET"].args(qx=target[0], qy=target[1],
                                                     qz=target[2], qw=target[3]))  # fmt: skip
    stuck_t = None
    for k in range(1200):
        t = k * 0.1
        if t >= 5.0 and not wheels[1].stuck:
            wheels[1].stuck, wheels[1].speed = True, wheels[1].speed
        adcs.step()
        if stuck_t is None and 1 in adcs.isolated:
            stuck_t = t
        # body: J ω̇ = −Σ τ_wheel (on the body) + m × b, over 0.1 s
        for _ in range(10):
            tw = np.array([0.0 if w.stuck else w._applied for w in wheels])
            b_b = quat.rotate(quat.conj(state["q"]), b_i)
            state["w"] = state["w"] + (-tw + np.cross(mtq.dipole, b_b)) / jb * 0.01
            state["q"] = quat.normalize(quat.mul(state["q"], quat.from_rotvec(state["w"] * 0.01)))
        for w in wheels:
            w.advance(0.1)
        core.clock.advance(100_000_000)
    assert stuck_t is not None and stuck_t - 5.0 <= 10.0, stuck_t
    assert "adcs.WHEEL_STUCK" in core.events.names()
    assert wheels[1].mode is WheelMode.IDLE and wheels[1].torque == 0.0
    assert wheels[0].mode is WheelMode.TORQUE and wheels[2].mode is WheelMode.TORQUE
    assert not adcs.wheels_failed
    assert quat.error_angle(state["q"], target) < 0.05
