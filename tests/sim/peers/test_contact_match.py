"""MuJoCo's contact matched to Hertz: a static load gives the Hertz depth, in MuJoCo."""

from __future__ import annotations

import numpy as np
import pytest

from sim.peers.contact_match import MatchedContact, hertz_depth_m, match

mujoco = pytest.importorskip("mujoco")

K_NODE, NODE_MASS_KG, RADIUS_M = 1.0e6, 5.46e-5, 5e-4


def _settled_depth_m(c: MatchedContact | None, mass_kg: float, load_n: float) -> float:
    """Depth (m) at which a sphere on slide joint z, pushed onto a fixed box by a constant
    load, comes to rest in MuJoCo (10 000 steps of 2 µs: overdamped contact; the default
    contact is still sinking then)."""
    attrs = ""
    if c is not None:
        imp = " ".join(f"{v:.12g}" for v in c.solimp)
        attrs = f'priority="1" solref="{c.solref[0]:.12g} {c.solref[1]:.12g}" solimp="{imp}"'
    xml = f"""<mujoco><option timestep="2e-6" gravity="0 0 {-load_n / mass_kg:.12g}"/>
      <worldbody><geom type="box" size="1 1 1" pos="0 0 -1"/>
      <body pos="0 0 {RADIUS_M}"><joint type="slide" axis="0 0 1"/>
      <geom type="sphere" size="{RADIUS_M}" mass="{mass_kg}" condim="1" {attrs}/></body>
      </worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_step(m, d, nstep=10000)
    assert c is None or abs(d.qvel[0]) < 1e-6  # matched: at rest
    return float(-d.qpos[0])


def test_static_depth_follows_hertz_in_mujoco() -> None:
    """Reference: Hertz δ = (F/K)^(2/3) (closed form), MuJoCo 3+/4 measured. Over the
    node load range 0.1–30 N the settled depth is within 12 % (the fit leaves ≤ 15 % in force) of
    Hertz; MuJoCo's default contact (solref 0.02) misses it by orders of magnitude."""
    c = match(K_NODE, 0.5, NODE_MASS_KG, (0.1, 30.0))
    assert c.fit_error < 0.15
    for load in (0.1, 1.0, 5.0, 30.0):
        want = float(hertz_depth_m(load, K_NODE))
        got = _settled_depth_m(c, NODE_MASS_KG, load)
        assert got == pytest.approx(want, rel=0.12), load
        assert float(c.static_force_n(got)) == pytest.approx(load, rel=1e-3)  # the model of it
    default = _settled_depth_m(None, NODE_MASS_KG, 1.0)
    assert default > 30 * float(hertz_depth_m(1.0, K_NODE))


def test_a_wrong_stiffness_is_seen() -> None:
    """Matched to 2 K, the depths are (1/2)^(2/3) = 0.63 of those of K: the calibration
    check against K fails (a doubled-stiffness model is caught)."""
    wrong = match(2 * K_NODE, 0.5, NODE_MASS_KG, (0.1, 30.0))
    depths = [_settled_depth_m(wrong, NODE_MASS_KG, f) for f in (0.3, 3.0, 30.0)]
    want = hertz_depth_m(np.array([0.3, 3.0, 30.0]), K_NODE)
    assert np.all(np.abs(np.array(depths) / want - 1.0) > 0.2)


def test_bad_load_range_is_refused() -> None:
    with pytest.raises(ValueError, match="loads"):
        match(K_NODE, 0.5, NODE_MASS_KG, (3.0, 1.0))
