"""Bolas: the front door. The `bolas` command dispatches to each package's own `cli.py`."""

__version__ = "0.1.0"
