"""Stuck-wheel detection: commanded torque against the measured change of wheel speed.

Between two speed readings of wheel ``i`` at ``t0`` and ``t1`` (``T = t1 − t0``) the
motor torque the ADCS commanded, held piecewise constant, predicts the change of wheel
momentum

    Δh_pred = ∫ τ_cmd dt − ½ (f(ω0) + f(ω1)) T,   f(ω) = c tanh(ω / ω_c) + b ω

(bearing friction, assumed; trapezoidal over the interval)
and the wheel reports ``Δh_meas = J (ω1 − ω0)``. The residual ``r = Δh_meas − Δh_pred``
is normalised by the uncertainty of a healthy wheel

    σ² = 2 (J q)² / 12 + (u c T)² + (λ Σ|Δτ_cmd|)²  [+ (c T)² if ω changed sign]

— the speed quantisation ``q`` of the wire (two readings, uniform error each), the
friction's uncertainty ``u`` (a fraction of the Coulomb friction ``c``, as a bearing
characterised on the ground knows it; plus the whole of ``c T`` when the speed crossed
zero, where the trapezoid misses the sign change), and the command latency ``λ`` (one
base frame: each change of the commanded torque reaches the motor up to ``λ`` late).
A sample counts against the wheel when ``|r| / σ > h``; the wheel is declared stuck
after ``n`` such samples in a row with the same sign. A seized wheel reports no speed
change (``Δh_meas = 0``), so ``r = −Δh_pred``: the test fires once the loop asks for more
than ``h σ / T`` of mean torque (about 4 µN·m at the defaults, 0.2 % of the motor's
limit), or, with no command, once the seized wheel fails to coast down on its friction
(any speed above a few ω_c: ``c T = 10 σ``). The price: a bearing whose friction differs
from ``c`` by more than ``h u`` (40 %) alarms while it spins, so the ground sets
``adcs.WHEEL_FRICTION_NM`` from the wheel's acceptance test. A wheel at rest and unused
cannot be told from a seized one, and need not be.

False alarm: if a healthy wheel's residual were Gaussian with the σ above, one sample
exceeds ``h = 4`` with probability ``2 Φ(−4) = 6.3e-5`` and ``n = 2`` same-sign samples in
a row ``≈ 2.0e-9`` per sample (one a second): below 1e-5 over a 1,226 s mission. The
quantisation and latency terms are bounds, not spreads (the true rate is lower for
them); the friction term is an assumed spread, and the SITL's whole default mission,
whose wheel model has exactly the assumed friction, raises no alarm.
Detection delay: ``n`` readings (``n × WHEEL_TLM_PERIOD_S`` = 2 s at the defaults) after
the loop's demand exceeds ``h σ / T``. Samples taken while the wheel reports a speed or
torque limit (its controller is clipping, the command does not hold) only re-base.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class WheelFdirParams:
    """Test parameters: ``inertia_kgm2`` J, ``friction_nm`` c and ``viscous_nms`` b
    *(assumed, the 1U wheel of SPEC.md §2)*, ``smoothing_radps`` ω_c, ``quant_radps`` q
    (the wire's speed resolution), ``friction_uncertainty`` u *(assumed)*, ``latency_s``
    λ, ``threshold`` h (in σ), ``count`` n."""

    inertia_kgm2: float = 2.9e-6
    friction_nm: float = 1.0e-5
    viscous_nms: float = 1.0e-8
    smoothing_radps: float = 0.1
    friction_uncertainty: float = 0.1
    quant_radps: float = 0.002
    latency_s: float = 0.02
    threshold: float = 4.0
    count: int = 2


class _Wheel:
    __slots__ = ("h_cmd", "lat", "speed", "streak", "t_cmd", "t_meas", "tau")

    def __init__(self) -> None:
        self.speed = math.nan  # last reading, rad/s
        self.t_meas = math.nan  # its time, s
        self.tau = 0.0  # torque commanded now, N·m
        self.t_cmd = math.nan  # when ``tau`` was commanded (or integrated up to), s
        self.h_cmd = 0.0  # ∫ τ_cmd dt since the last reading, N·m·s
        self.lat = 0.0  # Σ |Δτ_cmd| λ since the last reading, N·m·s
        self.streak = 0  # same-sign exceedances in a row (signed)


class WheelResidualTest:
    """The residual test for ``n_wheels`` wheels (see the module docstring)."""

    def __init__(self, params: WheelFdirParams | None = None, n_wheels: int = 3) -> None:
        self.p = params or WheelFdirParams()
        self._w = [_Wheel() for _ in range(n_wheels)]
        #: last normalised residual of each wheel (NaN before two readings)
        self.z = [math.nan] * n_wheels

    def reset(self) -> None:
        """Forget every reading and command (the wheels go idle or out of torque mode)."""
        n = len(self._w)
        self._w = [_Wheel() for _ in range(n)]
        self.z = [math.nan] * n

    def command(self, i: int, t_s: float, torque_nm: float) -> None:
        """Wheel ``i`` is commanded ``torque_nm`` from ``t_s`` on."""
        w = self._w[i]
        if math.isfinite(w.t_cmd):
            w.h_cmd += w.tau * (t_s - w.t_cmd)
        w.lat += abs(torque_nm - w.tau) * self.p.latency_s
        w.tau, w.t_cmd = torque_nm, t_s

    def _friction(self, speed_radps: float) -> float:
        p = self.p
        return (
            p.friction_nm * math.tanh(speed_radps / p.smoothing_radps) + p.viscous_nms * speed_radps
        )

    def measure(self, i: int, t_s: float, speed_radps: float, limited: bool = False) -> bool:
        """A speed reading of wheel ``i`` at ``t_s``; True when the wheel is now declared
        stuck. ``limited``: the wheel reports a speed or torque limit (only re-bases)."""
        p, w = self.p, self._w[i]
        if math.isfinite(w.t_cmd):
            w.h_cmd += w.tau * (t_s - w.t_cmd)
            w.t_cmd = t_s
        stuck = False
        if math.isfinite(w.t_meas) and not limited and t_s > w.t_meas:
            T = t_s - w.t_meas
            fric = 0.5 * (self._friction(w.speed) + self._friction(speed_radps))
            r = p.inertia_kgm2 * (speed_radps - w.speed) - (w.h_cmd - fric * T)
            crossed = (w.speed > 0.0) != (speed_radps > 0.0)
            sigma = math.sqrt(
                2.0 * (p.inertia_kgm2 * p.quant_radps) ** 2 / 12.0
                + (p.friction_uncertainty * p.friction_nm * T) ** 2
                + (p.friction_nm * T if crossed else 0.0) ** 2
                + w.lat**2
            )
            z = r / sigma
            self.z[i] = z
            if abs(z) > p.threshold:
                sign = 1 if z > 0 else -1
                w.streak = w.streak + sign if w.streak * sign > 0 else sign
            else:
                w.streak = 0
            stuck = abs(w.streak) >= p.count
        elif limited:
            w.streak = 0
        w.speed, w.t_meas = speed_radps, t_s
        w.h_cmd = w.lat = 0.0
        return stuck
