"""Contact for the plant (SPEC.md §3.2–3.3): exact signed distance against a convex target,
persistent contact normals, Hertz normal force, Anderson friction with an implicit per-node
update, reaction wrench on the target. See README.md in this folder for the API.
"""
