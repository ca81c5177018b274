"""Load a scene by built-in name or from a TOML path, with optional overrides."""

from __future__ import annotations

import hashlib
import json
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from sim.scenes.schema import Scene

BUILTIN_DIR = Path(__file__).with_name("builtin")


def builtin_names() -> list[str]:
    """Names of the scenes shipped in ``sim/scenes/builtin`` (file stem = name)."""
    return sorted(p.stem for p in BUILTIN_DIR.glob("*.toml"))


def _merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def scene_dict(name_or_path: str | Path) -> dict[str, Any]:
    """The raw TOML table of a built-in name or a file path (not yet validated)."""
    text = str(name_or_path)
    path = Path(text)
    if not path.suffix and (BUILTIN_DIR / f"{text}.toml").exists():
        path = BUILTIN_DIR / f"{text}.toml"
    if not path.exists():
        raise FileNotFoundError(
            f"scene {text!r}: no such file and not a built-in scene "
            f"(built-ins: {', '.join(builtin_names())})"
        )
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"scene {str(path)!r}: invalid TOML: {error}") from error


def load_scene(name_or_path: str | Path, overrides: dict[str, Any] | None = None) -> Scene:
    """Validated scene from a built-in name or TOML path; ``overrides`` (nested tables)
    are merged over the file before validation. Raises ``FileNotFoundError`` or
    ``ValueError`` (pydantic ``ValidationError``) naming the field and the value."""
    data = scene_dict(name_or_path)
    if overrides:
        data = _merge(data, overrides)
    return Scene.model_validate(data)


def describe_validation(
    where: str, error: ValidationError, names: Mapping[str, str] | None = None
) -> str:
    """One line per problem of a pydantic ``error``: ``where: FIELD = VALUE: why``, the
    field as a dotted path (or its name in ``names``, e.g. the command-line option) and the
    value given (omitted for a missing field)."""
    parts = []
    for e in error.errors():
        loc = ".".join(str(p) for p in e["loc"]) or "value"
        loc = (names or {}).get(loc, loc)
        given = "" if e["type"] == "missing" else f" = {e.get('input')!r}"
        parts.append(f"{loc}{given}: {e['msg']}")
    return f"{where}: " + "; ".join(parts)


def load_scene_checked(name_or_path: str | Path, overrides: dict[str, Any] | None = None) -> Scene:
    """:func:`load_scene` for a user-facing edge: a validation error becomes a
    ``ValueError`` naming the scene (file or built-in), each field and its value."""
    try:
        return load_scene(name_or_path, overrides)
    except ValidationError as error:
        raise ValueError(describe_validation(f"scene {str(name_or_path)!r}", error)) from None


def scene_sha256(scene: Any) -> str:
    """Content hash of a validated scene: SHA-256 of its canonical JSON (every field,
    defaults included, keys sorted), so two files that say the same thing hash alike and
    any change of a value changes it."""
    data = json.dumps(scene.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(data.encode()).hexdigest()
