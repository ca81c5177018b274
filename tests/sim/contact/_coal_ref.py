"""Reference signed distances from coal (independent GJK/EPA library), for the tests."""

from __future__ import annotations

import coal
import numpy as np
from scipy.spatial import ConvexHull

from sim.physics.contact.polyhedron import Polyhedron

# coal's defaults (gjk_tolerance 1e-6, epa_tolerance 1e-6) are far looser than the 1e-9 the
# comparison asks for; these tightened values are what the tests use.
COAL_TOL = 1e-14
COAL_MAX_ITER = 2000


def coal_convex(poly: Polyhedron) -> coal.Convex:
    """The polyhedron as a coal.Convex (triangulated hull of its vertices)."""
    hull = ConvexHull(poly.vertices)
    vs = coal.StdVec_Vec3s()
    for v in poly.vertices:
        vs.append(np.asarray(v, dtype=np.float64))
    tris = coal.StdVec_Triangle()
    for s in hull.simplices:
        tris.append(coal.Triangle(int(s[0]), int(s[1]), int(s[2])))
    return coal.Convex(vs, tris)


def _request() -> coal.DistanceRequest:
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    req.gjk_tolerance = COAL_TOL
    req.epa_tolerance = COAL_TOL
    req.gjk_max_iterations = COAL_MAX_ITER
    req.epa_max_iterations = COAL_MAX_ITER
    return req


def coal_signed_distance(target: coal.Convex, shape, R: np.ndarray, p: np.ndarray):
    """(signed distance, normal target → shape) between target at identity and shape at (R, p)."""
    req = _request()
    res = coal.DistanceResult()
    coal.distance(target, coal.Transform3s(), shape, coal.Transform3s(R, p), req, res)
    return res.min_distance, np.array(res.normal)
