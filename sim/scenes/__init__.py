"""Scenes: TOML files validated by ``sim.scenes.schema`` (built-ins in ``builtin/``)."""

from sim.scenes.loader import builtin_names, load_scene

__all__ = ["builtin_names", "load_scene"]
