"""Reaction wheel motor controller and bearing friction.

Controller: speed mode τ_m = clip(k_p (ω_set − ω), ±τ_max); torque mode τ_m =
clip(τ_set, ±τ_max); idle τ_m = 0. Speed limit: no motor torque that would drive |ω|
beyond ω_max (flag ``speed_limited``). Friction on the wheel: τ_f = −(c tanh(ω/ω_c) + b ω)
(Coulomb, smoothed over ω_c, plus viscous). Net torque the body applies to the wheel:
τ_m + τ_f. Motor current I = I_0 + |τ_m| / k_t.
Defaults *(assumed, 1U-class wheel)*: τ_max 2 mN·m, ω_max 600 rad/s, c 10 µN·m,
b 1e-8 N·m·s, k_t 5 mN·m/A.
"""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field

IDLE, SPEED, TORQUE = 0, 1, 2
_tanh = math.tanh


class WheelParams(BaseModel):
    """Wheel and controller parameters."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    max_torque_nm: float = Field(default=0.002, gt=0.0)
    max_speed_radps: float = Field(default=600.0, gt=0.0)
    coulomb_nm: float = Field(default=1.0e-5, ge=0.0)
    coulomb_smoothing_radps: float = Field(default=0.1, gt=0.0)
    viscous_nms: float = Field(default=1.0e-8, ge=0.0)
    speed_gain_nms: float = Field(default=1.0e-4, gt=0.0)
    kt_nm_per_a: float = Field(default=0.005, gt=0.0)
    idle_current_a: float = Field(default=0.02, ge=0.0)


class WheelController:
    """The wheel's controller state; the wheel speed itself lives in the plant."""

    def __init__(self, params: WheelParams | None = None) -> None:
        self.p = params or WheelParams()
        self.mode = IDLE
        self.speed_set = 0.0
        self.torque_set = 0.0
        self.max_torque_nm = self.p.max_torque_nm
        self.max_speed_radps = self.p.max_speed_radps
        self.motor_torque_nm = 0.0
        self.speed_limited = False
        self.torque_limited = False
        # the frozen parameters, read once (update runs for every wheel every frame)
        self._kp = self.p.speed_gain_nms
        self._c = self.p.coulomb_nm
        self._wc = self.p.coulomb_smoothing_radps
        self._b = self.p.viscous_nms

    def friction_nm(self, speed_radps: float) -> float:
        """Bearing friction torque on the wheel, N·m."""
        p = self.p
        return -(p.coulomb_nm * math.tanh(speed_radps / p.coulomb_smoothing_radps)
                 + p.viscous_nms * speed_radps)  # fmt: skip

    def update(self, speed_radps: float) -> float:
        """Motor torque for the current speed; returns the net torque on the wheel."""
        mode = self.mode
        if mode == IDLE and self.max_torque_nm > 0.0:
            # the general path's floats for idle: raw 0 → τ = +0.0, not torque-limited,
            # and τ·ω > 0 never holds, so not speed-limited (the usual latched frame)
            self.torque_limited = False
            self.speed_limited = False
            self.motor_torque_nm = 0.0
            return 0.0 + -(self._c * _tanh(speed_radps / self._wc) + self._b * speed_radps)
        max_w = self.max_speed_radps
        if mode == SPEED:
            set_w = max(min(self.speed_set, max_w), -max_w)
            raw = self._kp * (set_w - speed_radps)
        elif mode == TORQUE:
            raw = self.torque_set
        else:
            raw = 0.0
        max_t = self.max_torque_nm
        tau = max(min(raw, max_t), -max_t)
        self.torque_limited = tau != raw
        limited = (speed_radps >= max_w or speed_radps <= -max_w) and tau * speed_radps > 0
        self.speed_limited = limited
        if limited:
            tau = 0.0
        self.motor_torque_nm = tau
        # friction_nm inlined (the same operations, so the same floats)
        return tau + -(self._c * _tanh(speed_radps / self._wc) + self._b * speed_radps)

    def current_a(self) -> float:
        """Motor current, A (sign of the torque)."""
        tau = self.motor_torque_nm
        return math.copysign(self.p.idle_current_a + abs(tau) / self.p.kt_nm_per_a, tau or 1.0)
