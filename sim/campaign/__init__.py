"""Monte Carlo campaigns: dispersed scenes, capture rate with its interval, envelopes.

``bolas campaign SCENE --vary NAME=DIST(...) --runs N --out DIR`` (``sim.campaign.cli``).
Modules: ``dispersion`` (spec parsing and sampling), ``scene_paths`` (names → scene
fields, aliases), ``plan`` (spec, seeds, cases), ``runners`` (case runners: scene +
overrides + seed → result), ``executors`` (serial, local processes, Dask), ``store``
(the campaign folder), ``stats`` (Wilson interval, envelope), ``report`` (table, plots),
``engine`` (run, resume, re-run one case), ``bench`` (cases per minute).
"""
