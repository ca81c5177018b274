"""Contact benchmark: µs per call of the compiled contact kernels (sim.physics.contact).

Run: ``.venv/bin/python benchmarks/contact.py [--json]`` (results also in benchmarks/contact.md).

What is measured (medians of repeated timings, numba caches warmed first):

``spheres_far_us``
    121 tether nodes (a 3-arm star, 2 m arms) 2.5 m from the 1.15 m cube target: every node
    culled by the broad phase. One ``update_sphere_contacts_kernel`` call (broad phase +
    narrow phase + persistence), timed inside a compiled loop (what a compiled step sees).
``spheres_wrapped_us``
    The same 121 nodes with the star wrapped over the cube (centre at the +y face, arms
    draped over the top, +x and -x faces): ~half the nodes near or in contact.
``spheres_python_call_us``
    The wrapped case through the Python entry point ``update_sphere_contacts`` (adds the
    dispatch and array allocation a Python caller pays).
``box_separated_us``, ``box_penetrating_us``
    ``box_polytope_kernel``: a 0.1 × 0.1 × 0.3 m module box vs the cube, in a compiled loop.
``box_python_call_us`` vs ``coal_box_us``
    The same query through ``box_vs_polyhedron`` and through coal (GJK/EPA, tolerances
    1e-14 as in the tests) from Python, side by side; ``ratio_coal_over_ours``.
``node_step_wrapped_us``
    ``node_contact_step_kernel`` (the fused pass: frame change, broad + narrow phase,
    persistence, Hertz, implicit damping + friction, reaction wrench) for the wrapped star
    on a rotating target, in a compiled loop; ``node_step_far_us`` the same, all far.
``implicit_update_per_contact_us``
    ``implicit_contact_update_kernel`` for 40 light nodes (slip speeds across the Stribeck
    range), per contact.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim.physics.contact.forces import implicit_contact_update_kernel
from sim.physics.contact.node_step import node_contact_step_kernel
from sim.physics.contact.params import ContactParams
from sim.physics.contact.persistence import (
    new_contact_state,
    update_sphere_contacts,
    update_sphere_contacts_kernel,
)
from sim.physics.contact.polyhedron import box_vertices, compile_polyhedron
from sim.physics.contact.queries import INSIDE_TOL_REL, box_polytope_kernel

RADIUS = 0.0005


@njit(cache=False)  # not cached: a cached caller would keep stale inlined kernels
def _loop_spheres(reps, c, r, poly_arrays, active, face, idx, sd, n, cp):
    sc, sr, lo, hi, v, nn, off, e, tol = poly_arrays
    k = 0
    for _ in range(reps):
        k = update_sphere_contacts_kernel(
            c, r, sc, sr, lo, hi, v, nn, off, e, tol, active, face, idx, sd, n, cp
        )
    return k


@njit(cache=False)  # not cached: a cached caller would keep stale inlined kernels
def _loop_box(reps, half, R, p, v, nn, off, e, tol):
    acc = 0.0
    for _ in range(reps):
        sd, _, _, _ = box_polytope_kernel(half, R, p, v, nn, off, e, tol)
        acc += sd
    return acc


@njit(cache=False)  # not cached: a cached caller would keep stale inlined kernels
def _loop_node_step(reps, r, vp, m, prm, frame, pa, active, face, ov, of, wr):
    p, R, com, V, w = frame
    sc, sr, lo, hi, v, nn, off, e, tol = pa
    k = 0
    for _ in range(reps):
        k, _ = node_contact_step_kernel(
            r, vp, vp, m, RADIUS, 1e-5, prm, p, R, com, V, w,
            sc, sr, lo, hi, v, nn, off, e, tol, active, face, ov, of, wr,
        )  # fmt: skip
    return k


@njit(cache=False)  # not cached: a cached caller would keep stale inlined kernels
def _loop_implicit(reps, vp, vq, nrm, fe, dt, m, prm, ov, of, ofn):
    for _ in range(reps):
        implicit_contact_update_kernel(vp, vq, nrm, fe, dt, m, prm, ov, of, ofn)


def _median_us(fn, reps: int, repeats: int = 7) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(reps)
        times.append((time.perf_counter() - t0) / reps * 1e6)
    return float(np.median(times))


def _star(center: np.ndarray, wrap: bool) -> np.ndarray:
    """121 nodes: hub + 3 arms × 40 nodes, 5 cm apart."""
    pts = [center]
    s = np.arange(1, 41) * 0.05
    if not wrap:
        for ang in (0.0, 2 * np.pi / 3, 4 * np.pi / 3):
            d = np.array([np.cos(ang), 0.0, np.sin(ang)])
            pts.extend(center + si * d for si in s)
        return np.array(pts)
    h = 0.575 + RADIUS * 0.5  # slightly pressed into the faces
    for d in (np.array([1.0, 0, 0]), np.array([-1.0, 0, 0]), np.array([0, 0, 1.0])):
        for si in s:  # along the +y face, then over the edge down the side
            if si < 0.575:
                pts.append(np.array([0.0, h, 0.0]) + si * d)
            else:
                down = si - 0.575
                pts.append(d * h + np.array([0.0, h - down, 0.0]))
    return np.array(pts)


def run() -> dict[str, Any]:
    poly = compile_polyhedron(box_vertices([0.575] * 3))
    arrays = (
        poly.sphere_center,
        poly.sphere_radius,
        poly.aabb_min,
        poly.aabb_max,
        poly.vertices,
        poly.normals,
        poly.offsets,
        poly.edges,
        INSIDE_TOL_REL * poly.scale,
    )
    out: dict[str, Any] = {"target": "cube 1.15 m (6 faces, 12 edges)", "nodes": 121}
    for name, nodes in (
        ("spheres_far_us", _star(np.array([0.0, -2.5, 0.0]), wrap=False)),
        ("spheres_wrapped_us", _star(np.zeros(3), wrap=True)),
    ):
        st = new_contact_state(len(nodes))
        bufs = (np.empty(121, np.int64), np.empty(121), np.empty((121, 3)), np.empty((121, 3)))
        k = _loop_spheres(1, nodes, RADIUS, arrays, st.active, st.face, *bufs)
        out[name] = _median_us(
            lambda r, nodes=nodes, st=st, bufs=bufs: _loop_spheres(
                r, nodes, RADIUS, arrays, st.active, st.face, *bufs
            ),
            20000,
        )
        out[name.replace("_us", "_contacts")] = int(k)
    nodes = _star(np.zeros(3), wrap=True)
    st = new_contact_state(121)
    out["spheres_python_call_us"] = _median_us(
        lambda r: [update_sphere_contacts(st, nodes, RADIUS, poly) for _ in range(r)], 2000
    )

    from scipy.spatial.transform import Rotation

    half = np.array([0.05, 0.05, 0.15])
    R = Rotation.from_euler("xyz", [0.3, 0.2, 0.1]).as_matrix()
    tol = INSIDE_TOL_REL * poly.scale
    pa = (poly.vertices, poly.normals, poly.offsets, poly.edges, tol)
    for name, p in (
        ("box_separated_us", np.array([0.3, 0.9, 0.1])),
        ("box_penetrating_us", np.array([0.3, 0.7, 0.1])),
    ):
        _loop_box(1, half, R, p, *pa)
        out[name] = _median_us(lambda r, p=p: _loop_box(r, half, R, p, *pa), 20000)

    from sim.physics.contact.queries import box_vs_polyhedron

    p = np.array([0.3, 0.7, 0.1])
    out["box_python_call_us"] = _median_us(
        lambda r: [box_vs_polyhedron(half, R, p, poly) for _ in range(r)], 2000
    )
    try:
        import coal

        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
        from tests.sim.contact._coal_ref import coal_convex, coal_signed_distance

        target = coal_convex(poly)
        box = coal.Box(*(2 * half))
        out["coal_box_us"] = _median_us(
            lambda r: [coal_signed_distance(target, box, R, p) for _ in range(r)], 2000
        )
        out["ratio_coal_over_ours"] = out["coal_box_us"] / out["box_python_call_us"]
    except ImportError:  # coal is in the dev extra
        out["coal_box_us"] = None

    rng = np.random.default_rng(1)
    frame = (np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3), np.radians([1.0, 0.5, 0.2]))
    m121 = np.full(121, 5.46e-5)
    prm = ContactParams()
    for name, nodes in (
        ("node_step_far_us", _star(np.array([0.0, -2.5, 0.0]), wrap=False)),
        ("node_step_wrapped_us", _star(np.zeros(3), wrap=True)),
    ):
        vel = rng.normal(scale=0.01, size=(121, 3))
        st = new_contact_state(121)
        bufs = (np.empty((121, 3)), np.empty((121, 3)), np.empty(6))
        _loop_node_step(1, nodes, vel, m121, prm, frame, arrays, st.active, st.face, *bufs)
        out[name] = _median_us(
            lambda r, nodes=nodes, vel=vel, st=st, bufs=bufs: _loop_node_step(
                r, nodes, vel, m121, prm, frame, arrays, st.active, st.face, *bufs
            ),
            5000,
        )

    k = 40
    vp = np.zeros((k, 3))
    vp[:, 0] = 10 ** rng.uniform(-5, -1, k)
    nrm = np.tile([0.0, 0.0, 1.0], (k, 1))
    fe = np.full(k, 0.1)
    m = np.full(k, 5.46e-5)
    ov, of, ofn = np.empty((k, 3)), np.empty((k, 3)), np.empty(k)
    prm = ContactParams()
    _loop_implicit(1, vp, vp, nrm, fe, 1e-5, m, prm, ov, of, ofn)
    out["implicit_update_per_contact_us"] = (
        _median_us(lambda r: _loop_implicit(r, vp, vp, nrm, fe, 1e-5, m, prm, ov, of, ofn), 2000)
        / k
    )
    return out


if __name__ == "__main__":
    res = run()
    if "--json" in sys.argv:
        print(json.dumps(res, indent=2))
    else:
        for key, val in res.items():
            print(f"{key:36s} {val:.3f}" if isinstance(val, float) else f"{key:36s} {val}")
