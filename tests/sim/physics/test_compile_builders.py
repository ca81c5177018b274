"""``compile_scene``'s builders, one fact each (closed forms, conservation, refusals)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.physics import compile as C  # noqa: N812
from sim.physics.model import Actuators
from sim.scenes import load_scene


def test_topology_is_a_star_of_chains_ordered_root_first() -> None:
    topo = C.topology(arms=3, nodes_per_arm=4)
    N, P = topo.n_nodes, len(topo.parent)
    assert (N, P) == (13, 16)
    assert all(0 <= topo.parent[i] < i for i in range(1, P)) and topo.parent[0] == -1
    for a in range(3):  # module a hangs from its arm's outermost node
        assert topo.parent[N + a] == 1 + a * 4 + 3 and topo.point_body[N + a] == a
    assert sorted(topo.elim_order.tolist()) == list(range(1, P))
    seen: set[int] = set()
    for i in topo.elim_order:  # children are eliminated before their parent
        assert all(j in seen for j in range(1, P) if topo.parent[j] == i)
        seen.add(int(i))


def test_point_masses_conserve_the_tether_and_module_mass() -> None:
    topo = C.topology(arms=3, nodes_per_arm=5)
    mass = C.point_masses(topo, segment_mass_kg=0.01, module_mass_kg=1.3)
    assert mass.sum() == pytest.approx(3 * 6 * 0.01 + 3 * 1.3, rel=1e-14)
    assert mass[0] == pytest.approx(3 * 0.5 * 0.01)  # hub: half of each first segment


def test_tether_segments_are_ea_over_l_with_critical_fraction_damping() -> None:
    scene = load_scene("capture-spin")
    tet = scene.tether
    topo = C.topology(tet.arms, tet.nodes_per_arm)
    mass = C.point_masses(topo, 0.01, 1.3)
    seg = C.tether_segments(scene, topo, mass)
    l0 = tet.arm_length_m / (tet.nodes_per_arm + 1)
    k = tet.youngs_modulus_pa * math.pi * tet.diameter_m**2 / 4 / l0
    assert seg.l0[1] == pytest.approx(l0) and seg.k[1:] == pytest.approx(k)
    i = 2
    m_red = mass[i] * mass[i - 1] / (mass[i] + mass[i - 1])
    assert seg.d[i] == pytest.approx(2 * tet.damping_ratio * math.sqrt(k * m_red))
    off = C.tether_segments(load_scene("tether-free"), topo, mass)
    assert not off.damping_on and not off.d.any()


def test_module_geometry_is_a_solid_cube() -> None:
    g = C.module_geometry(size_m=0.1, mass_kg=1.2, n_modules=2)
    assert g.inertia_B == pytest.approx(np.full((2, 3), 1.2 * 0.01 / 6))
    assert np.abs(g.box_B).max() == pytest.approx(0.05) and len({tuple(c) for c in g.box_B}) == 8
    assert g.attach_B[0].tolist() == [-0.05, 0.0, 0.0]


def test_drag_is_left_out_below_the_tolerance_with_its_bound() -> None:
    scene = load_scene("capture-spin", {"forces": {"drag": "auto"}})
    d = C.drag(scene, node_mass_min_kg=0.01)
    bound = d.entry["error_bound_m"]
    assert bound == pytest.approx(0.5 * d.entry["force_per_node_n"] / 0.01 * scene.horizon_s**2)
    assert d.on == (bound >= scene.tolerance_m)
    tight = C.drag(
        load_scene("capture-spin", {"forces": {"drag": "auto"}, "tolerance_m": 1e-30}), 0.01
    )
    assert tight.on and tight.factor > 0.0 and "reason" not in tight.entry


def test_force_models_without_target_leave_contact_out_as_absent_physics() -> None:
    scene = load_scene("tether-snap")
    d = C.drag(scene, 0.01)
    fm, on, left = C.force_models(scene, damping_on=True, drag_=d, inputs=Actuators.zeros(3))
    assert not (fm.contact or fm.module_contact or fm.friction or fm.grip or fm.thrust)
    reasons = {e["model"]: e for e in left}
    assert reasons["node_contact"]["reason"] == "no target"
    assert reasons["node_contact"]["error_bound_m"] == 0.0
    assert "tether_damping" in on


def test_target_geometry_of_a_box() -> None:
    scene = load_scene("capture-spin")
    tg = C.target_geometry(scene)
    h = np.array(scene.target.half_extents_m)
    assert len(tg.normals) == 6 and tg.bounding_radius == pytest.approx(float(np.linalg.norm(h)))
    e = 2 * h
    m = scene.target.mass_kg
    assert tg.inertia == pytest.approx(m / 12 * np.array([e[1]**2 + e[2]**2, e[0]**2 + e[2]**2,
                                                             e[0]**2 + e[1]**2]))  # fmt: skip


def test_contact_constants_give_both_views_the_same_numbers() -> None:
    cc, node, module = C.contact_constants(load_scene("capture-spin"))
    assert (node.K, node.d_c, module.K, module.d_c) == (
        cc.node_stiffness, cc.node_damping, cc.module_stiffness, cc.module_damping)  # fmt: skip
    assert node.mu_s == module.mu_s == cc.mu_static and node.n == cc.exponent


def test_step_refuses_above_the_limit_and_substeps_below_it() -> None:
    model, _ = C.compile_scene(load_scene("tether-snap"))
    limit = model.report.limits["symplectic_euler"]
    with pytest.raises(C.StepLimitError, match="stability limit"):
        C.compile_scene(load_scene("tether-snap", {"integrator": {"dt_s": 2 * limit}}))
    sub, _ = C.compile_scene(
        load_scene("tether-snap", {"integrator": {"dt_s": 2.5 * limit, "substep": True}})
    )
    assert sub.report.substeps == 3 and sub.dt_s * 3 == pytest.approx(2.5 * limit)


def test_initial_data_is_the_stretched_star_with_its_momentum() -> None:
    scene = load_scene("capture-spin")
    model, data = C.compile_scene(scene)
    N, ini = model.n_nodes, scene.initial
    r = np.linalg.norm(data.x[N:] - data.x[0], axis=1)
    assert r == pytest.approx(scene.tether.arm_length_m * ini.extension + scene.modules.size_m / 2)
    p = (model.mass[:, None] * data.v).sum(axis=0) / model.mass.sum()
    assert p == pytest.approx(np.array(ini.velocity_I_m_s), abs=1e-12)  # no spin, no perturbation
    assert data.ccache.shape[1] == 7 and not data.latch.any()
