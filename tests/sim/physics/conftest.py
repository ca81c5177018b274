"""Shared helpers: compile small variants of the built-in scenes."""

from __future__ import annotations

from typing import Any

import pytest

from sim.physics.compile import compile_scene
from sim.scenes import load_scene


@pytest.fixture
def build():
    def _build(name: str, **overrides: Any):
        return compile_scene(load_scene(name, overrides))

    return _build
