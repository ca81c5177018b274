"""Contact parameters (SPEC.md §3.2 Hertz normal force, §3.3 Anderson friction).

One NamedTuple of floats so compiled kernels can take it as one argument. The defaults are the
study's values for the light tether nodes; module-versus-target contact needs its own, stiffer
values (SPEC §3.2: with these a 1.3 kg module at 15 m/s sinks ~0.9 m) — the scene sets them.
"""

from __future__ import annotations

import math
from typing import NamedTuple


class ContactParams(NamedTuple):
    """Hertz + damping normal force and Anderson (Coulomb–Stribeck) friction.

    K : Hertz stiffness, N/m^n (SPEC: 500 N/m^1.5).
    n : Hertz exponent, dimensionless (3/2).
    d_c : normal damping, N·s/m (0.5).
    mu_s : static friction coefficient (0.7).
    mu_d : dynamic (Coulomb) friction coefficient (0.5).
    v_s : Stribeck speed, m/s (0.001).
    p : Stribeck exponent (2).
    k_t : tanh regularisation gain, s/m (10000).
    """

    K: float = 500.0
    n: float = 1.5
    d_c: float = 0.5
    mu_s: float = 0.7
    mu_d: float = 0.5
    v_s: float = 0.001
    p: float = 2.0
    k_t: float = 10000.0


TETHER_CONTACT = ContactParams()
"""The study's values (SPEC §3.2, §3.3), meant for the light tether nodes."""


def validate_contact_params(params: ContactParams) -> ContactParams:
    """Return ``params`` as floats, or raise ValueError naming the first bad field."""
    vals = {}
    for name, value in params._asdict().items():
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"contact.{name}: expected a finite number, got {value!r}")
        vals[name] = v
    positive = ("K", "n", "v_s", "p", "k_t")
    for name in positive:
        if vals[name] <= 0.0:
            raise ValueError(f"contact.{name}: expected > 0, got {vals[name]!r}")
    for name in ("d_c", "mu_d"):
        if vals[name] < 0.0:
            raise ValueError(f"contact.{name}: expected >= 0, got {vals[name]!r}")
    if vals["mu_s"] < vals["mu_d"]:
        raise ValueError(f"contact.mu_s: expected >= mu_d ({vals['mu_d']!r}), got {vals['mu_s']!r}")
    return ContactParams(**vals)
