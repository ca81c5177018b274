"""SPEC §3.8 (3): elastic contact with every dissipation off conserves energy and momentum.

Scene: capture-still (dynamic 300 kg target), symplectic Euler at 2 µs. The tether hits
the target at 0.065 s; by 0.3 s the arms have wrapped two edges of the -y face.
"""

from __future__ import annotations

from sim.accuracy.conservation import drift

SE_2US = {"integrator": {"method": "symplectic_euler", "dt_s": 2e-6}}


def test_momentum_to_roundoff_and_a_missing_reaction_is_seen() -> None:
    """Reference: Newton's third law (closed form). Contact reactions go to the dynamic
    target at the contact point: linear and angular momentum of plant + target hold to
    1e-12 of their scale through the impact. With a kinematic target (takes no
    reaction, a model missing the reaction force) the same check fails."""
    res = drift("capture-still", SE_2US, horizon_s=0.1, sample_s=5e-3)
    assert res["momentum_rel"] < 1e-12 and res["angular_momentum_rel"] < 1e-12
    wrong = drift("capture-still", {**SE_2US, "target": {"kind": "kinematic"}}, 0.1, 5e-3)
    assert wrong["momentum_rel"] > 1e-6


def test_energy_check_sees_contact_damping() -> None:
    """Reference: energy conservation (closed form). Up to the first wrap (0.17 s) the
    elastic capture holds its energy to 1e-4 of E0 (symplectic oscillation only); with
    the study's node contact damping d_c = 0.5 N·s/m left on — a dissipative model — the
    same check sees a loss above 1e-4."""
    ok = drift("capture-still", SE_2US, horizon_s=0.17, sample_s=5e-3)
    assert ok["energy_max_rel"] < 1e-4
    damped = drift("capture-still", {**SE_2US, "contact": {"node_damping_n_s_m": 0.5}}, 0.17, 5e-3)
    assert damped["energy_max_rel"] > 1e-4


def test_elastic_wrap_conserves_energy() -> None:
    """Reference: energy conservation (closed form). Through the impact and the wrap of
    the arms over two edges (to 0.225 s) the energy holds to 1e-4 (with the fix: 4.2e-5,
    the symplectic oscillation; 5e-6 at 1 µs). Today nodes pressed into an edge slide
    round it keeping their depth along the old face's normal (3.6–4.2 mm instead of
    0.5 mm) and the surplus Hertz energy vanishes when they leave: −1.04e-3 at 0.181 s,
    −2.6e-3 by 0.225 s."""
    res = drift("capture-still", SE_2US, horizon_s=0.225, sample_s=5e-3)
    assert res["energy_max_rel"] < 1e-4, res
