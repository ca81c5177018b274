"""The wheel controller's fast ``update`` is the documented law, float for float.

Reference: the module docstring's law written out plainly below (speed mode
τ_m = clip(k_p (clip(ω_set) − ω), ±τ_max), torque mode clip(τ_set), idle 0; no torque
beyond ω_max; friction −(c tanh(ω/ω_c) + b ω)) — the code before it was inlined.
"""

import math
import struct

from hypothesis import given, settings
from hypothesis import strategies as st

from sim.devices.models.wheel import IDLE, SPEED, TORQUE, WheelController, WheelParams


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


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


@settings(max_examples=300, deadline=None)
@given(st.one_of(_f, st.sampled_from([0.0, -0.0, 700.0, -700.0, 1e300, -1e300])),
       st.one_of(st.floats(1e-9, 0.005), st.sampled_from([0.0, -0.0, -1e-3])),
       st.floats(1.0, 700.0))  # fmt: skip
def test_idle_update_is_the_law_bit_for_bit(w, max_t, max_w) -> None:
    """Idle (the latched frames' fast path, and the general path for a zero or negative
    torque limit): net torque and motor torque bit for bit (sign of zero included), and
    the limit flags, as the reference law."""
    c = WheelController()
    c.mode, c.max_speed_radps, c.max_torque_nm = IDLE, max_w, max_t
    c.speed_limited = c.torque_limited = True  # stale flags must be overwritten
    want = _reference(c, w)
    net = c.update(w)
    assert _bits(net) == _bits(want[0]) and _bits(c.motor_torque_nm) == _bits(want[1])
    assert (c.speed_limited, c.torque_limited) == want[2:]
