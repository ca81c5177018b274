"""The wheel controller's fast ``update`` is the documented law, float for float.

Reference: the module docstring's law written out plainly below (speed mode
τ_m = clip(k_p (clip(ω_set) − ω), ±τ_max), torque mode clip(τ_set), idle 0; no torque
beyond ω_max; friction −(c tanh(ω/ω_c) + b ω)) — the code before it was inlined.
"""

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from sim.devices.models.wheel import SPEED, TORQUE, WheelController, WheelParams


def _reference(c: WheelController, w: float) -> tuple[float, float, bool, bool]:
    p = c.p
    if c.mode == SPEED:
        set_w = max(min(c.speed_set, c.max_speed_radps), -c.max_speed_radps)
        raw = p.speed_gain_nms * (set_w - w)
    elif c.mode == TORQUE:
        raw = c.torque_set
    else:
        raw = 0.0
    tau = max(min(raw, c.max_torque_nm), -c.max_torque_nm)
    torque_limited = tau != raw
    speed_limited = abs(w) >= c.max_speed_radps and tau * w > 0
    if speed_limited:
        tau = 0.0
    friction = -(p.coulomb_nm * math.tanh(w / p.coulomb_smoothing_radps) + p.viscous_nms * w)
    return tau + friction, tau, speed_limited, torque_limited


_f = st.floats(-1e3, 1e3, allow_nan=False)


@settings(max_examples=500, deadline=None)
@given(st.integers(0, 2), _f, st.floats(-0.01, 0.01), _f, st.floats(1.0, 700.0),
       st.floats(1e-5, 0.005), st.floats(1e-6, 1e-3))  # fmt: skip
def test_update_is_the_law(mode, speed_set, torque_set, w, max_w, max_t, kp) -> None:
    c = WheelController(WheelParams(speed_gain_nms=kp))
    c.mode, c.speed_set, c.torque_set = mode, speed_set, torque_set
    c.max_speed_radps, c.max_torque_nm = max_w, max_t
    want = _reference(c, w)
    net = c.update(w)
    assert (net, c.motor_torque_nm, c.speed_limited, c.torque_limited) == want
