"""Plant physics (SPEC.md §3): lumped-mass Kelvin–Voigt tether, rigid modules, target,
drag, contact (``sim.physics.contact``), integrators, guards.

A scene (``sim.scenes``) is compiled once into an immutable model and a mutable state
(``sim.physics.model``); the stepping kernels (``sim.physics.kernels``) take plain arrays.
"""
