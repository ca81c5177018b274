"""Contact-scene accuracy as SPEC.md §3.8 measures it: short horizon, ensembles, energy."""
