"""ADCS: attitude estimation, B-dot detumble, 3-axis pointing, momentum management.

Frames and conventions (DESIGN.md): ``q_IB`` scalar last rotates body vectors into the
inertial frame ``I``; wheels 0, 1, 2 spin about body x, y, z; a wheel motor torque
``τ_w`` acts on the body as ``−τ_w``.

* **Estimation** — a complementary (Mahony) filter: the gyro rate is integrated,
  ``q ← q ⊗ exp(ω_c dt / 2)``, with ``ω_c = ω_gyro + k_mag (b̂_meas × b̂_pred)`` where
  ``b̂_pred = R(q)ᵀ b̂_ref``. Over a capture's minutes the frame ``I`` is treated as
  inertial (DESIGN.md) and the geomagnetic field as fixed in it, so ``b̂_ref`` is the
  first valid field sample rotated into ``I`` (the filter is initialised at ``q = 1``:
  ``I`` is the body frame at boot). While latched, a valid vision pose also corrects
  ``q`` towards ``q_IT ⊗ q_TC ⊗ q_CB`` with gain ``VISION_GAIN``, where ``q_IT`` is frozen
  at the latch (the module then moves with the target).
* **Detumble (B-dot)** — ``m = k (ω × b)`` (= −k Ḃ_B with Ḃ_B = −ω × b), clipped to the coil
  limit. The torque ``m × b = −k |b|² ω⊥`` only removes energy: for ω ⊥ b and an
  isotropic inertia ``J``, ``|ω|`` decays as ``exp(−k |b|² t / J)``.
* **Pointing** — PD on the quaternion error ``q_e = q_ITgt* ⊗ q_IB``:
  ``τ = −K_p · 2 sgn(q_e,w) q_e,v − K_d ω``, wheels commanded with ``−τ`` (clipped).
  The attitude target is the attitude held when pointing starts (the deployer releases a
  module with its tethered face to the hub, so holding it keeps the nozzles firing away
  from the tether) or ``SET_TARGET``.
* **Momentum management** — above ``DUMP_START`` of the wheel capacity, the coils dump:
  ``m = k_d (h × b) / |b|²``, whose torque ``m × b = −k_d h⊥`` drains the wheels.
* **Saturation** — a wheel at ``SAT_FRACTION`` of its speed limit (or reporting its
  limit flag) raises ``WHEEL_SATURATED``; saturated for ``SAT_TIMEOUT_S``, or a wheel that
  stops answering, makes the ADCS fall back to magnetic-only control (wheels idle,
  B-dot) with ``WHEELS_FALLBACK`` until ``RESET_WHEELS``. ``IMU_SAFE_COUNT`` invalid IMU
  readings in a row put the module in SAFE (``IMU_LOST``): no attitude knowledge.
* **Stuck wheel** — each wheel reading is checked against the torque commanded since the
  last one (``fsw.apps.wheel_fdir``: residual test, threshold ``STUCK_SIGMA`` σ on
  ``STUCK_COUNT`` readings in a row; false-alarm rate and detection delay stated there).
  A stuck wheel is isolated (``WHEEL_STUCK``: idled, no longer commanded) and the other
  two carry on; the lost axis' torque goes to the coils (``m = b × τ / |b|²``, whose
  torque ``m × b`` is the part of ``τ`` across the field) until ``RESET_WHEELS``.

Modes by mission phase: STOWED off; DEPLOYED and SAFE detumble; SEPARATION, APPROACH,
CAPTURE point; LATCHED, MAPPING, DISPOSAL hold (estimation only, every
``HOLD_PERIOD_S``, wheels idle: the module moves with the target).

``DETUMBLED`` (the capture sequencer's DEPLOYED exit): body rate below
``DETUMBLED_RADPS`` = 0.035 rad/s (2 °/s, a usual B-dot exit rate). It must lie above
the rate of a module that turns with a spinning target (SPEC.md §3.5: |[1, 0.5, 0.2]
°/s| = 0.0199 rad/s), which no detumble can or should remove; tip-off rates from a
deployer are several °/s, so the test still separates a tumble from a spin.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence

import numpy as np

from fsw.apps import quat
from fsw.apps.topics import POSE_TOPIC
from fsw.apps.wheel_fdir import WheelFdirParams, WheelResidualTest
from fsw.core.commands import Arg, CommandArgs, CommandError, NoArgs, command
from fsw.core.component import Component
from fsw.core.events import EventSpec, Severity
from fsw.core.executive import FlightCore
from fsw.core.modes import Mode
from fsw.core.parameters import ParameterSpec
from fsw.core.telemetry import TelemetrySpec, TlmType
from hal.devices.imu import Imu
from hal.devices.magnetorquer import Magnetorquers
from hal.devices.vision import PoseReading
from hal.devices.wheel import ReactionWheel


class AdcsMode(enum.IntEnum):
    """What the ADCS does (the value is telemetry)."""

    OFF = 0
    DETUMBLE = 1
    POINT = 2
    HOLD = 3


#: mission mode -> ADCS mode
AUTO_MODE: dict[Mode, AdcsMode] = {
    Mode.STOWED: AdcsMode.OFF,
    Mode.DEPLOYED: AdcsMode.DETUMBLE,
    Mode.SAFE: AdcsMode.DETUMBLE,
    Mode.SEPARATION: AdcsMode.POINT,
    Mode.APPROACH: AdcsMode.POINT,
    Mode.CAPTURE: AdcsMode.POINT,
    Mode.LATCHED: AdcsMode.HOLD,
    Mode.MAPPING: AdcsMode.HOLD,
    Mode.DISPOSAL: AdcsMode.HOLD,
}


class TargetArgs(CommandArgs):
    qx: float = Arg(ge=-1.0, le=1.0, description="target q_IB x")
    qy: float = Arg(ge=-1.0, le=1.0, description="target q_IB y")
    qz: float = Arg(ge=-1.0, le=1.0, description="target q_IB z")
    qw: float = Arg(ge=-1.0, le=1.0, description="target q_IB w (scalar)")


class ModeArgs(CommandArgs):
    mode: str = Arg(description="AUTO (follow the mission phase), OFF, DETUMBLE, POINT, HOLD")


class Adcs(Component):
    """Attitude determination and control of one module (see module docstring)."""

    NAME = "adcs"
    ID = 0x20
    DESCRIPTION = "attitude estimation, B-dot, pointing, momentum management"

    KP = ParameterSpec(1, 5.0e-4, ge=0.0, le=0.1, units="N·m/rad", description="pointing P")
    KD = ParameterSpec(2, 1.5e-3, ge=0.0, le=0.1, units="N·m·s/rad", description="pointing D")
    BDOT_GAIN = ParameterSpec(3, 5.0e4, ge=0.0, le=1e8, units="A·m²·s/T")
    MAX_DIPOLE = ParameterSpec(4, 0.2, ge=0.0, le=10.0, units="A·m²", description="coil limit")
    WHEEL_MAX_TORQUE = ParameterSpec(5, 0.002, ge=0.0, le=0.065, units="N·m")
    WHEEL_MAX_SPEED = ParameterSpec(6, 600.0, ge=1.0, le=6000.0, units="rad/s")
    WHEEL_INERTIA = ParameterSpec(7, 2.9e-6, ge=1e-9, le=1e-2, units="kg·m²")
    SAT_FRACTION = ParameterSpec(8, 0.9, ge=0.1, le=1.0, description="saturation threshold")
    SAT_TIMEOUT_S = ParameterSpec(9, 10.0, ge=0.0, le=600.0, units="s")
    DUMP_START = ParameterSpec(10, 0.5, ge=0.0, le=1.0, description="dump above this fill")
    DUMP_GAIN = ParameterSpec(11, 0.02, ge=0.0, le=10.0, units="1/s")
    MAG_GAIN = ParameterSpec(12, 0.5, ge=0.0, le=10.0, units="rad/s", description="Mahony k")
    VISION_GAIN = ParameterSpec(13, 0.1, ge=0.0, le=1.0, description="vision blend per sample")
    HOLD_PERIOD_S = ParameterSpec(14, 1.0, ge=0.0, le=60.0, units="s")
    WHEEL_TLM_PERIOD_S = ParameterSpec(15, 1.0, ge=0.0, le=60.0, units="s")
    DETUMBLED_RADPS = ParameterSpec(
        16, 0.035, ge=0.0, le=1.0, units="rad/s",
        description="2 deg/s: above a target's spin (SPEC §3.5, 0.0199 rad/s) a latched "
        "module turns with",
    )  # fmt: skip
    IMU_SAFE_COUNT = ParameterSpec(
        17, 50, ge=1, le=100000, description="consecutive invalid IMU readings before SAFE"
    )
    STUCK_SIGMA = ParameterSpec(
        18, 4.0, ge=1.0, le=100.0, description="stuck-wheel residual threshold, in sigma"
    )
    STUCK_COUNT = ParameterSpec(
        19, 2, ge=1, le=100, description="same-sign exceedances in a row for a stuck wheel"
    )
    WHEEL_FRICTION_NM = ParameterSpec(
        20, 1.0e-5, ge=0.0, le=1e-2, units="N·m", description="wheel Coulomb friction (assumed)"
    )

    Q_IB = TelemetrySpec(1, TlmType.RECORD, "", "estimated attitude q_IB (x, y, z, w)")
    RATE = TelemetrySpec(2, TlmType.F64, "rad/s", "body rate magnitude (gyro)")
    POINTING_ERROR = TelemetrySpec(3, TlmType.F64, "rad", "angle to the attitude target")
    WHEEL_SPEED = TelemetrySpec(4, TlmType.RECORD, "rad/s", "wheel speeds x, y, z")
    WHEEL_MOMENTUM = TelemetrySpec(5, TlmType.F64, "N·m·s", "|h| of the wheels")
    DIPOLE = TelemetrySpec(6, TlmType.RECORD, "A·m²", "commanded dipole")
    ADCS_MODE = TelemetrySpec(7, TlmType.STR, "", "ADCS mode")
    SATURATIONS = TelemetrySpec(8, TlmType.U64, "", "wheel saturation episodes")
    IMU_FAILURES = TelemetrySpec(9, TlmType.U64, "", "invalid IMU readings")
    DETUMBLED = TelemetrySpec(10, TlmType.BOOL, "", "body rate below DETUMBLED_RADPS")
    WHEELS_ISOLATED = TelemetrySpec(11, TlmType.U64, "", "bit i: wheel i isolated (stuck)")
    WHEEL_RESIDUAL = TelemetrySpec(12, TlmType.RECORD, "", "stuck-wheel residuals, sigma")

    MODE_CHANGED = EventSpec(1, Severity.INFO, "ADCS mode {old} -> {new}")
    WHEEL_SATURATED = EventSpec(2, Severity.WARNING, "wheel {axis} saturated at {speed:.1f} rad/s")
    WHEELS_FALLBACK = EventSpec(
        3, Severity.WARNING, "wheels unusable ({reason}): magnetic-only control"
    )
    IMU_INVALID = EventSpec(4, Severity.WARNING, "IMU reading invalid: {fault}")
    IMU_LOST = EventSpec(6, Severity.ERROR, "IMU invalid {count} times in a row: SAFE")
    MOMENTUM_DUMP = EventSpec(5, Severity.INFO, "momentum dump started at |h| = {h:.2e} N·m·s")
    WHEEL_STUCK = EventSpec(
        7, Severity.WARNING, "wheel {axis} stuck (residual {z:.1f} sigma): isolated, "
        "two wheels and the coils carry on",
    )  # fmt: skip

    def __init__(
        self,
        core: FlightCore,
        imu: Imu | None,
        wheels: Sequence[ReactionWheel] = (),
        magnetorquers: Magnetorquers | None = None,
    ) -> None:
        super().__init__(core.services)
        self.core = core
        self.imu = imu
        self.wheels = tuple(wheels)
        self.mtq = magnetorquers
        self.override: AdcsMode | None = None
        self.mode = AdcsMode.OFF
        self.q_IB = quat.IDENTITY.copy()
        self.q_target: np.ndarray | None = None
        self.b_ref_I: np.ndarray | None = None
        self.q_IT: np.ndarray | None = None
        self.q_BC = quat.IDENTITY.copy()  # camera mount (boresight along body +z)
        self.w_B = np.zeros(3)
        self.b_B = np.full(3, np.nan)
        self.wheel_speed = np.zeros(3)
        self.dipole = np.zeros(3)
        self._last_t: float | None = None
        self._last_hold = -math.inf
        self._last_wheel_tlm = -math.inf
        self._sat_since: float | None = None
        self._dumping = False
        self.wheels_failed = len(self.wheels) != 3
        self._wheel_failures = 0
        self.saturations = 0
        self.imu_failures = 0
        self._imu_streak = 0
        self.isolated: set[int] = set()
        self.fdir: WheelResidualTest | None = None
        self._poses = core.bus.subscribe(core.bus.topic(POSE_TOPIC, PoseReading), depth=1)
        self.set_tlm(self.ADCS_MODE, self.mode.name)

    # ---------------------------------------------------------------- commands
    @command(1, TargetArgs)
    def set_target(self, args: TargetArgs) -> str:
        """Set the pointing target q_IB (normalised)."""
        q = np.array([args.qx, args.qy, args.qz, args.qw])
        if not float(q @ q) > 1e-6:
            raise CommandError("target quaternion has zero norm")
        self.q_target = quat.normalize(q)
        return f"target {self.q_target.round(4).tolist()}"

    @command(2, ModeArgs)
    def set_adcs_mode(self, args: ModeArgs) -> str:
        """Override the ADCS mode, or AUTO to follow the mission phase."""
        name = args.mode.upper()
        if name == "AUTO":
            self.override = None
        elif name in AdcsMode.__members__:
            self.override = AdcsMode[name]
        else:
            raise CommandError(f"mode {args.mode!r}: expected AUTO, OFF, DETUMBLE, POINT, HOLD")
        return f"ADCS mode {name}"

    @command(3, NoArgs)
    def reset_wheels(self, args: NoArgs) -> str:
        """Clear the wheel fallback (after the cause is understood)."""
        if len(self.wheels) != 3:
            raise CommandError("this module has no three wheels")
        self.wheels_failed = False
        self._wheel_failures = 0
        self._sat_since = None
        self.isolated.clear()
        self.fdir = None
        self.set_tlm(self.WHEELS_ISOLATED, 0)
        return "wheels enabled"

    # ---------------------------------------------------------------- helpers
    def wanted_mode(self) -> AdcsMode:
        """The mode the ADCS should be in now."""
        mode = self.override if self.override is not None else AUTO_MODE[self.core.modes.mode]
        if mode is AdcsMode.POINT and self.wheels_failed:
            return AdcsMode.DETUMBLE
        return mode

    def _enter(self, mode: AdcsMode) -> None:
        old, self.mode = self.mode, mode
        self.emit(self.MODE_CHANGED, old=old.name, new=mode.name)
        self.set_tlm(self.ADCS_MODE, mode.name)
        if mode is AdcsMode.POINT:
            self.q_target = self.q_IB.copy() if self.override is None else self.q_target
            if self.q_target is None:
                self.q_target = self.q_IB.copy()
        elif mode in (AdcsMode.HOLD, AdcsMode.OFF, AdcsMode.DETUMBLE):
            self._idle_wheels()
        self.fdir = None  # the residual test starts afresh in each pointing spell
        if mode in (AdcsMode.OFF, AdcsMode.HOLD):
            self._command_dipole(np.zeros(3))

    def _idle_wheels(self) -> None:
        for w in self.wheels:
            w.idle()

    def _command_dipole(self, m: np.ndarray) -> None:
        if self.mtq is None:
            return
        limit = self.param(self.MAX_DIPOLE)
        m = np.clip(m, -limit, limit)
        if np.array_equal(m, self.dipole) and not np.any(m):
            return  # zero already commanded
        self.dipole = m
        self.mtq.set_dipole_am2(m)
        self.set_tlm(self.DIPOLE, m.tolist())

    # ---------------------------------------------------------------- estimation
    def estimate(self, w_B: np.ndarray, b_B: np.ndarray, dt: float) -> None:
        """One filter step with gyro rate ``w_B`` (rad/s), field ``b_B`` (T), ``dt`` (s)."""
        w_c = w_B
        nb = math.sqrt(float(b_B @ b_B))
        if nb > 0.0 and math.isfinite(nb):
            b_hat = b_B / nb
            if self.b_ref_I is None:
                self.b_ref_I = quat.rotate(self.q_IB, b_hat)
            b_pred = quat.rotate(quat.conj(self.q_IB), self.b_ref_I)
            w_c = w_B + self.param(self.MAG_GAIN) * quat.cross(b_hat, b_pred)
        if dt > 0.0:
            self.q_IB = quat.normalize(quat.mul(self.q_IB, quat.from_rotvec(w_c * dt)))

    def vision_update(self, pose: PoseReading) -> None:
        """While holding (latched): correct q_IB with the target pose (see docstring)."""
        if self.mode is not AdcsMode.HOLD or not pose.valid:
            return
        q_CT = quat.normalize(np.asarray(pose.q_CT, dtype=float))
        if self.q_IT is None:  # freeze the target's attitude at the first latched pose
            self.q_IT = quat.normalize(quat.mul(self.q_IB, quat.mul(self.q_BC, q_CT)))
            return
        q_CB = quat.conj(self.q_BC)
        q_meas = quat.normalize(quat.mul(self.q_IT, quat.mul(quat.conj(q_CT), q_CB)))
        if float(q_meas @ self.q_IB) < 0.0:
            q_meas = -q_meas
        g = self.param(self.VISION_GAIN)
        self.q_IB = quat.normalize((1.0 - g) * self.q_IB + g * q_meas)

    # ---------------------------------------------------------------- control laws
    def bdot_dipole(self, w_B: np.ndarray, b_B: np.ndarray) -> np.ndarray:
        """``m = k (ω × b)`` (A·m²), before clipping."""
        return self.param(self.BDOT_GAIN) * quat.cross(w_B, b_B)

    def pd_torque(self, w_B: np.ndarray) -> np.ndarray:
        """Body torque (N·m) of the PD law towards ``q_target``."""
        assert self.q_target is not None
        qe = quat.mul(quat.conj(self.q_target), self.q_IB)
        sign = 1.0 if qe[3] >= 0.0 else -1.0
        return -self.param(self.KP) * 2.0 * sign * qe[:3] - self.param(self.KD) * w_B

    def dump_dipole(self, h: np.ndarray, b_B: np.ndarray) -> np.ndarray:
        """``m = k_d (h × b) / |b|²`` (A·m²)."""
        nb2 = float(b_B @ b_B)
        if not nb2 > 0.0:
            return np.zeros(3)
        return self.param(self.DUMP_GAIN) * quat.cross(h, b_B) / nb2

    # ---------------------------------------------------------------- the task
    def step(self) -> None:
        """One control cycle (scheduled in a rate group, e.g. 10 Hz)."""
        mode = self.wanted_mode()
        if mode is not self.mode:
            self._enter(mode)
        if mode is AdcsMode.OFF or self.imu is None:
            return
        now = self.clock.now_ns() * 1e-9
        if mode is AdcsMode.HOLD:
            if now - self._last_hold < self.param(self.HOLD_PERIOD_S):
                return
            self._last_hold = now
        r = self.imu.read()
        if not r.valid:
            self.imu_failures += 1
            self.set_tlm(self.IMU_FAILURES, self.imu_failures)
            if self.imu_failures == 1 or self.imu_failures % 50 == 0:
                self.emit(self.IMU_INVALID, fault=r.fault.value)
            self._imu_streak += 1
            if self._imu_streak == self.param(self.IMU_SAFE_COUNT):
                self.emit(self.IMU_LOST, count=self._imu_streak)
                self.core.modes.request(Mode.SAFE, f"adcs: IMU invalid ({r.fault.value})")
            return
        self._imu_streak = 0
        w, b = r.w_B_radps, r.b_B_t
        dt = 0.0 if self._last_t is None else min(max(r.t_s - self._last_t, 0.0), 1.0)
        self._last_t = r.t_s
        self.w_B, self.b_B = w, b
        self.estimate(w, b, dt)
        pose = self._poses.pop()
        if pose is not None:
            self.vision_update(pose)
        rate = math.sqrt(float(w @ w))
        self.set_tlm(self.RATE, rate)
        self.set_tlm(self.DETUMBLED, rate < self.param(self.DETUMBLED_RADPS))
        if mode is AdcsMode.DETUMBLE:
            self._command_dipole(self.bdot_dipole(w, b))
        elif mode is AdcsMode.POINT:
            self._point(now, w, b)
        self.set_tlm(self.Q_IB, self.q_IB.tolist())

    def _residual_test(self) -> WheelResidualTest:
        if self.fdir is None:
            params = WheelFdirParams(
                inertia_kgm2=self.param(self.WHEEL_INERTIA),
                friction_nm=self.param(self.WHEEL_FRICTION_NM),
                threshold=self.param(self.STUCK_SIGMA),
                count=self.param(self.STUCK_COUNT),
            )
            self.fdir = WheelResidualTest(params, len(self.wheels))
        return self.fdir

    def _point(self, now: float, w: np.ndarray, b: np.ndarray) -> None:
        tau = self.pd_torque(w)
        limit = self.param(self.WHEEL_MAX_TORQUE)
        cmd = np.clip(-tau, -limit, limit)
        fdir = self._residual_test()
        for i, wheel in enumerate(self.wheels):
            if i in self.isolated:
                continue
            result = wheel.set_torque_nm(float(cmd[i]))
            if not result.ok:
                self._wheel_failure(f"wheel {i}: {result.fault.value}")
                return
            fdir.command(i, now, float(cmd[i]))
        assert self.q_target is not None
        self.set_tlm(self.POINTING_ERROR, quat.error_angle(self.q_target, self.q_IB))
        if now - self._last_wheel_tlm >= self.param(self.WHEEL_TLM_PERIOD_S):
            self._last_wheel_tlm = now
            self._wheel_telemetry(now)
        h = self.param(self.WHEEL_INERTIA) * self.wheel_speed
        capacity = self.param(self.WHEEL_INERTIA) * self.param(self.WHEEL_MAX_SPEED)
        hmax = float(np.max(np.abs(h)))
        m = np.zeros(3)
        if self.isolated:  # the lost axes' torque across the field, from the coils
            lost = np.zeros(3)
            for i in self.isolated:
                lost[i] = tau[i]
            nb2 = float(b @ b)
            if nb2 > 0.0:
                m = quat.cross(b, lost) / nb2
        if hmax > self.param(self.DUMP_START) * capacity:
            if not self._dumping:
                self._dumping = True
                self.emit(self.MOMENTUM_DUMP, h=float(np.linalg.norm(h)))
            self._command_dipole(m + self.dump_dipole(h, b))
        elif self._dumping or self.isolated:
            self._dumping = False
            self._command_dipole(m)

    def _wheel_telemetry(self, now: float) -> None:
        max_speed = self.param(self.WHEEL_MAX_SPEED)
        saturated = None
        for i, wheel in enumerate(self.wheels):
            t = wheel.read_telemetry()
            if not t.valid:
                self._wheel_failure(f"wheel {i}: {t.fault.value}")
                return
            self.wheel_speed[i] = t.speed_radps
            if i in self.isolated:
                continue
            limited = t.speed_limited or t.torque_limited
            if self._residual_test().measure(i, t.t_s, t.speed_radps, limited):
                self._isolate(i)
                continue
            if t.speed_limited or abs(t.speed_radps) >= self.param(self.SAT_FRACTION) * max_speed:
                saturated = (i, t.speed_radps)
        self._wheel_failures = 0
        if self.fdir is not None:
            # null, not NaN, before a wheel's first residual: the record goes out as JSON
            z_sigma = [round(z, 3) if z == z else None for z in self.fdir.z]
            self.set_tlm(self.WHEEL_RESIDUAL, z_sigma)
        self.set_tlm(self.WHEEL_SPEED, self.wheel_speed.tolist())
        self.set_tlm(
            self.WHEEL_MOMENTUM,
            float(np.linalg.norm(self.wheel_speed)) * self.param(self.WHEEL_INERTIA),
        )
        if saturated is None:
            self._sat_since = None
            return
        if self._sat_since is None:
            self._sat_since = now
            self.saturations += 1
            self.set_tlm(self.SATURATIONS, self.saturations)
            self.emit(self.WHEEL_SATURATED, axis=saturated[0], speed=saturated[1])
        elif now - self._sat_since >= self.param(self.SAT_TIMEOUT_S):
            self._fallback(f"wheel {saturated[0]} saturated for {now - self._sat_since:.1f} s")

    def _isolate(self, i: int) -> None:
        self.isolated.add(i)
        z = self.fdir.z[i] if self.fdir is not None else math.nan
        self.wheels[i].idle()
        self.emit(self.WHEEL_STUCK, axis=i, z=z)
        self.set_tlm(self.WHEELS_ISOLATED, sum(1 << k for k in self.isolated))
        if len(self.isolated) >= 2:
            self._fallback(f"wheels {sorted(self.isolated)} stuck")

    def _wheel_failure(self, reason: str) -> None:
        self._wheel_failures += 1
        if self._wheel_failures >= 3:
            self._fallback(reason)

    def _fallback(self, reason: str) -> None:
        if self.wheels_failed:
            return
        self.wheels_failed = True
        self._sat_since = None
        self.emit(self.WHEELS_FALLBACK, reason=reason)
        self._idle_wheels()
