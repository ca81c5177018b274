"""Hertz normal contact and contact persistence, through the full 3-D query pipeline.

References: the closed-form maximum Hertz penetration of an undamped impact,
delta_max = (5 m v0^2 / (4 K))^(2/5) (energy balance m v0^2/2 = K delta^(5/2) / (5/2)), and
energy conservation (an undamped contact returns the node at its impact speed).
"""

from __future__ import annotations

import numpy as np
import pytest

from sim.physics.contact.params import ContactParams
from sim.physics.contact.persistence import new_contact_state, update_sphere_contacts
from sim.physics.contact.polyhedron import box_vertices, compile_polyhedron
from sim.physics.contact.queries import sphere_vs_polyhedron

CUBE = compile_polyhedron(box_vertices([0.575, 0.575, 0.575]))  # SPEC §3.6 target
RADIUS = 0.0005  # tether radius, m (1 mm tether)


def _accel(x: np.ndarray, state, m: float, prm: ContactParams, persistent: bool) -> np.ndarray:
    """Hertz force (no damping) on one node from the cube, divided by its mass."""
    if persistent:
        c = update_sphere_contacts(state, x[None], RADIUS, CUBE)
        if len(c.nodes) == 0:
            return np.zeros(3)
        sd, n = c.signed_distance[0], c.normal[0]
    else:
        sd_a, n_a, _ = sphere_vs_polyhedron(x[None], RADIUS, CUBE)
        sd, n = sd_a[0], n_a[0]
        if sd >= 0:
            return np.zeros(3)
    return prm.K * (-sd) ** prm.n * n / m


def _drop(m: float, v0: float, prm: ContactParams, dt: float, persistent: bool = True):
    """Velocity Verlet: node starts just above the +z face moving down at v0."""
    x = np.array([0.1, -0.2, 0.575 + RADIUS + 1e-4])
    v = np.array([0.0, 0.0, -v0])
    state = new_contact_state(1)
    a = _accel(x, state, m, prm, persistent)
    max_depth = 0.0
    for _ in range(int(10.0 * (5 * m * v0**2 / (4 * prm.K)) ** 0.4 / v0 / dt)):
        v_half = v + 0.5 * dt * a
        x = x + dt * v_half
        a = _accel(x, state, m, prm, persistent)
        v = v_half + 0.5 * dt * a
        max_depth = max(max_depth, 0.575 + RADIUS - x[2])
        if (x[2] > 0.575 + RADIUS + 2e-4 and v[2] > 0) or abs(x[2]) > 2.0:
            break
    return max_depth, x, v


@pytest.mark.parametrize(
    ("m", "v0"),
    [(5.46e-5, 0.5), (1.3, 15.0)],  # a 5 cm tether node; a module on the study's soft contact
)
def test_hertz_drop_reaches_closed_form_max_penetration(m: float, v0: float) -> None:
    """Undamped drop on a face: max depth = (5 m v0²/(4K))^(2/5) and the node rebounds at v0."""
    prm = ContactParams(d_c=0.0)
    expected = (5 * m * v0**2 / (4 * prm.K)) ** 0.4
    dt = expected / v0 / 2000
    depth, x, v = _drop(m, v0, prm, dt)
    assert depth == pytest.approx(expected, rel=1e-5)
    assert v[2] == pytest.approx(v0, rel=1e-6)  # energy conserved: rebounds at impact speed
    assert x[2] > 0.575  # left through the face it entered


def test_deep_penetration_keeps_entry_normal_and_exits_the_way_it_came() -> None:
    """A 1.3 kg body at 15 m/s on the soft tether contact sinks 0.88 m into a 1.15 m cube —
    past its centre. The persistent contact keeps the +z entry normal and pushes it back out
    of the top; the nearest-face normal (no persistence) flips and ejects it from the bottom."""
    prm = ContactParams(d_c=0.0)
    dt = 1e-5
    depth, x, v = _drop(1.3, 15.0, prm, dt, persistent=True)
    assert depth > 0.575  # went past the medial plane
    assert x[2] > 0.575 and v[2] > 0  # out through the top, moving up
    _, x_bad, v_bad = _drop(1.3, 15.0, prm, dt, persistent=False)
    assert x_bad[2] < 0.0 and v_bad[2] < 0  # the failure the persistence prevents


def test_persistent_state_kinematic_path_and_release() -> None:
    """Node moved straight down through the cube: every step reports normal +z and depth
    measured from the top face; it is released (and forgotten) once separated."""
    state = new_contact_state(1)
    for z in np.linspace(0.58, -0.5, 200):
        c = update_sphere_contacts(state, np.array([[0.2, 0.1, z]]), RADIUS, CUBE)
        if 0.575 + RADIUS - z > 0:
            np.testing.assert_allclose(c.normal[0], [0, 0, 1])
            assert c.signed_distance[0] == pytest.approx(-(0.575 + RADIUS - z), abs=1e-12)
            assert state.active[0] and state.face[0] >= 0
    c = update_sphere_contacts(state, np.array([[0.2, 0.1, 5.0]]), RADIUS, CUBE)
    assert len(c.nodes) == 0 and not state.active[0] and state.face[0] == -1


def test_shallow_contact_follows_the_node_over_an_edge() -> None:
    """Shallow contact (centre outside) slides over the +x/+z edge: the normal turns
    continuously from +z to +x, as the exact closest point dictates."""
    state = new_contact_state(1)
    angles = np.linspace(0.0, np.pi / 2, 50)
    rho = RADIUS * 0.5
    edge = np.array([0.575, 0.0, 0.575])
    for th in angles:
        p = edge + rho * np.array([np.sin(th), 0.0, np.cos(th)])
        c = update_sphere_contacts(state, p[None], RADIUS, CUBE)
        np.testing.assert_allclose(c.normal[0], [np.sin(th), 0, np.cos(th)], atol=1e-9)
        assert c.signed_distance[0] == pytest.approx(rho - RADIUS, abs=1e-12)


def test_box_deep_penetration_keeps_entry_axis() -> None:
    """A 0.1 × 0.1 × 0.34 m module box pushed down through the cube's +z face past its centre:
    the persistent query keeps normal +z and depth measured from the top face; the plain
    (minimum-overlap) query flips to -z once past the middle."""
    from sim.physics.contact.queries import (
        box_vs_polyhedron,
        box_vs_polyhedron_persistent,
        new_box_contact_state,
    )

    half = np.array([0.05, 0.05, 0.17])
    R = np.eye(3)
    state = new_box_contact_state()
    flipped = False
    for zc in np.linspace(0.575 + 0.18, -0.3, 300):
        p = np.array([0.1, 0.05, zc])
        sd, n, wb, wt = box_vs_polyhedron_persistent(half, R, p, CUBE, state)
        _, n0, _, _ = box_vs_polyhedron(half, R, p, CUBE)
        bottom = zc - 0.17
        if bottom < 0.575:
            np.testing.assert_allclose(n, [0, 0, 1], atol=1e-12)
            assert sd == pytest.approx(-(0.575 - bottom), abs=1e-12)
            np.testing.assert_allclose(wb - wt, sd * n, atol=1e-12)
            flipped |= n0[2] < 0
        else:
            assert state[0] == -1
    assert flipped  # the failure the persistence prevents


def test_box_shallow_contact_follows_rolling_over_an_edge() -> None:
    """Shallow (< min half extent) contacts follow the exact minimum-overlap axis: a box
    pressed 1 mm into the +z face then the +x face gets +z then +x normals."""
    from sim.physics.contact.queries import box_vs_polyhedron_persistent, new_box_contact_state

    half = np.array([0.05, 0.05, 0.05])
    state = new_box_contact_state()
    sd, n, _, _ = box_vs_polyhedron_persistent(half, np.eye(3), [0.3, 0, 0.624], CUBE, state)
    np.testing.assert_allclose(n, [0, 0, 1])
    for t in np.linspace(0.0, 1.0, 40):  # move around the +x/+z edge staying ~1 mm deep
        ang = t * np.pi / 2
        c = np.array([0.575, 0.0, 0.575]) + 0.049 * np.array([np.sin(ang), 0, np.cos(ang)])
        sd, n, _, _ = box_vs_polyhedron_persistent(half, np.eye(3), c, CUBE, state)
        assert sd < 0
    np.testing.assert_allclose(n, [1, 0, 0], atol=1e-12)
