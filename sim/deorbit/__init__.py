"""De-orbit analysis (SPEC.md §4): atmosphere models, orbital lifetime, drag-device sizing,
propulsion budget and an optional electrodynamic tether.

Modules, one job each:

- :mod:`sim.deorbit.atmosphere` — density models (exponential table, NRLMSIS via pymsis)
  with solar-activity presets; :func:`~sim.deorbit.atmosphere.get_atmosphere`.
- :mod:`sim.deorbit.lifetime` — orbit-averaged circular decay (fast sweep), required
  ballistic coefficient, period change per revolution.
- :mod:`sim.deorbit.propagate` — reference: direct numerical propagation (scipy).
- :mod:`sim.deorbit.shield` — drag-shield loads and plate-deflection bound.
- :mod:`sim.deorbit.budget` — Tsiolkovsky Δv budget (numpy/math only).
- :mod:`sim.deorbit.tether` — electrodynamic tether Lorentz drag in a dipole field.
"""
