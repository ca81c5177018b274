"""Scene overrides given on the command line (``--set '{"target": {...}}'``)."""

from __future__ import annotations

import json
from typing import Any


def parse_overrides(text: str | None) -> dict[str, Any]:
    """The JSON object of a ``--set`` option (``{}`` when absent), merged into a scene by
    ``sim.scenes.loader.load_scene``. Anything but a JSON object is a ValueError naming it."""
    if not text:
        return {}
    try:
        value = json.loads(text)
    except json.JSONDecodeError as error:
        raise ValueError(f"--set: expected a JSON object, got {text!r} ({error})") from error
    if not isinstance(value, dict):
        raise ValueError(f"--set: expected a JSON object, got {text!r}")
    return value
