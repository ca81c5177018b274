"""Contact for the plant (SPEC.md §3.2–3.3): exact signed distance against a convex target,
persistent contact normals, Hertz normal force, Anderson friction with an implicit per-node
update, reaction wrench on the target. See README.md in this folder for the API.

The Python entry points are re-exported here; the ``*_kernel`` functions (numba, plain
arrays) live in the submodules for callers that are themselves compiled.
"""

from sim.physics.contact.forces import (
    implicit_contact_velocity_update,
)
from sim.physics.contact.node_step import NodeContactResult, node_contact_step
from sim.physics.contact.params import TETHER_CONTACT, ContactParams, validate_contact_params
from sim.physics.contact.persistence import (
    ContactState,
    SphereContacts,
    new_contact_state,
    update_sphere_contacts,
)
from sim.physics.contact.polyhedron import Polyhedron, box_vertices, compile_polyhedron
from sim.physics.contact.queries import (
    box_vs_polyhedron,
    box_vs_polyhedron_persistent,
    broad_phase_spheres,
    new_box_contact_state,
    sphere_vs_polyhedron,
)
from sim.physics.contact.reaction import reaction_wrench
from sim.physics.contact.segments import segment_vs_segment, self_contact_candidates

__all__ = [
    "TETHER_CONTACT",
    "ContactParams",
    "ContactState",
    "NodeContactResult",
    "Polyhedron",
    "SphereContacts",
    "box_vertices",
    "box_vs_polyhedron",
    "box_vs_polyhedron_persistent",
    "broad_phase_spheres",
    "compile_polyhedron",
    "implicit_contact_velocity_update",
    "new_box_contact_state",
    "new_contact_state",
    "node_contact_step",
    "reaction_wrench",
    "segment_vs_segment",
    "self_contact_candidates",
    "sphere_vs_polyhedron",
    "update_sphere_contacts",
    "validate_contact_params",
]
