"""Map varied names onto scene fields: dotted schema paths and a table of aliases.

A **dotted path** names any field of ``sim.scenes.schema.Scene``: ``horizon_s``,
``target.mass_kg``, ``contact.mu_dynamic``; one component of a vector field is
``target.omega_T_deg_s[2]`` (index 0, 1 or 2). The path is checked against the schema
before anything runs; an unknown name is refused naming the closest table's fields.

**Aliases** are the convenient names of mission design; each maps one number onto the
scene's real fields, relative to the base scene (the scene file plus ``--set``):

======================  =====================================================================
alias                   meaning → scene field
======================  =====================================================================
``target.spin_deg_s``   target spin rate magnitude (deg/s) about the base scene's own spin
                        axis: ``target.omega_T_deg_s = value · unit(base omega_T_deg_s)``;
                        the +z axis of the target frame T when the base target does not spin
``approach.speed_m_s``  approach speed (m/s) of the star along the base scene's direction:
                        ``initial.velocity_I_m_s = value · unit(base velocity_I_m_s)``; +y of
                        I (SPEC §3.6) when the base star is at rest
``approach.distance_m`` distance (m) of the hub from the target centre at t = 0, along the
                        base scene's line: ``initial.hub_position_I_m = value · unit(base
                        hub_position_I_m)``; −y of I when the base hub is at the origin
======================  =====================================================================

A negative value of an alias reverses the axis (a spin the other way, an approach away).
"""

from __future__ import annotations

import math
import re
import types
import typing
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel

from sim.scenes.schema import Scene

_NAME = re.compile(r"([A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*)(?:\[(\d+)\])?")


@dataclass(frozen=True)
class Alias:
    """A convenient name: the scene field it sets, its unit, and how (value → vector)."""

    field: tuple[str, str]
    unit: str
    doc: str
    default_axis: tuple[float, float, float]


ALIASES: dict[str, Alias] = {
    "target.spin_deg_s": Alias(
        ("target", "omega_T_deg_s"),
        "deg/s",
        "target spin rate about the base scene's spin axis (+z of T if it does not spin)",
        (0.0, 0.0, 1.0),
    ),
    "approach.speed_m_s": Alias(
        ("initial", "velocity_I_m_s"),
        "m/s",
        "star approach speed along the base scene's velocity direction (+y of I if at rest)",
        (0.0, 1.0, 0.0),
    ),
    "approach.distance_m": Alias(
        ("initial", "hub_position_I_m"),
        "m",
        "hub distance from the target centre at t = 0 along the base scene's line (−y of I)",
        (0.0, -1.0, 0.0),
    ),
}


@dataclass(frozen=True)
class Target:
    """Where a varied name lands: field path (table names then field), optional vector
    component, or the alias it expands."""

    name: str
    path: tuple[str, ...]
    index: int | None = None
    alias: Alias | None = None


def _split(name: str) -> tuple[list[str], int | None]:
    m = _NAME.fullmatch(name)
    if m is None:
        raise ValueError(
            f"--vary name {name!r}: expected a dotted scene path (e.g. target.mass_kg, "
            "target.omega_T_deg_s[2]) or an alias"
        )
    return m[1].split("."), (int(m[2]) if m[2] is not None else None)


def _is_vector(annotation: Any) -> bool:
    """True for ``Vec3`` (a 3-tuple) or ``Vec3 | None``."""
    args = [annotation]
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
    return any(typing.get_origin(a) is tuple and len(typing.get_args(a)) == 3 for a in args)


def resolve(name: str) -> Target:
    """The scene field of a varied ``name`` (alias or dotted path), checked against the
    schema. Raises ``ValueError`` naming the name and the fields that exist there."""
    if name in ALIASES:
        alias = ALIASES[name]
        return Target(name, alias.field, None, alias)
    parts, index = _split(name)
    model: type[BaseModel] = Scene
    for depth, part in enumerate(parts):
        fields = model.model_fields
        if part not in fields:
            where = ".".join(parts[:depth]) or "the scene"
            known = ", ".join(sorted(fields))
            aliases = ", ".join(sorted(ALIASES))
            raise ValueError(
                f"--vary name {name!r}: {part!r} is not a field of {where} "
                f"(fields: {known}; aliases: {aliases})"
            )
        annotation = fields[part].annotation
        last = depth == len(parts) - 1
        sub = annotation if isinstance(annotation, type) else None
        if last:
            if sub is not None and issubclass(sub, BaseModel):
                raise ValueError(
                    f"--vary name {name!r}: {'.'.join(parts)} is a table; name one of its "
                    f"fields ({', '.join(sorted(sub.model_fields))})"
                )
            if index is not None:
                if not _is_vector(annotation):
                    raise ValueError(
                        f"--vary name {name!r}: {'.'.join(parts)} is not a vector; "
                        "drop the [k] index"
                    )
                if index > 2:
                    raise ValueError(f"--vary name {name!r}: index {index} of a 3-vector; 0..2")
        elif sub is None or not issubclass(sub, BaseModel):
            raise ValueError(f"--vary name {name!r}: {'.'.join(parts[: depth + 1])} has no fields")
        else:
            model = sub
    return Target(name, tuple(parts), index, None)


def _unit(vector: Any, default: tuple[float, float, float]) -> tuple[float, float, float]:
    if vector is None:
        return default
    norm = math.sqrt(sum(float(c) ** 2 for c in vector))
    if norm == 0.0:
        return default
    return (float(vector[0]) / norm, float(vector[1]) / norm, float(vector[2]) / norm)


def _get(tree: dict[str, Any], path: tuple[str, ...]) -> Any:
    node: Any = tree
    for p in path:
        node = node.get(p) if isinstance(node, dict) else None
    return node


def _set(tree: dict[str, Any], path: tuple[str, ...], value: Any) -> None:
    node = tree
    for p in path[:-1]:
        node = node.setdefault(p, {})
    node[path[-1]] = value


def overrides_for(
    targets: list[Target], values: dict[str, Any], base: dict[str, Any]
) -> dict[str, Any]:
    """Nested scene overrides setting every target to its value.

    ``base`` is the base scene's full ``model_dump()`` (defaults included): aliases take
    their axis from it and a vector component keeps the other components. Later targets
    act on what earlier ones set (``approach.speed_m_s`` then ``initial.velocity_I_m_s[0]``
    changes x of the scaled vector)."""
    out: dict[str, Any] = {}

    def current(path: tuple[str, ...]) -> Any:
        v = _get(out, path)
        return v if v is not None else _get(base, path)

    for t in targets:
        value = values[t.name]
        if t.alias is not None:
            axis = _unit(_get(base, t.path), t.alias.default_axis)
            _set(out, t.path, [float(value) * a for a in axis])
        elif t.index is not None:
            vector = current(t.path)
            if vector is None:
                raise ValueError(
                    f"--vary name {t.name!r}: {'.'.join(t.path)} is not set in the base scene, "
                    "so one component cannot be varied; vary the whole field via --set"
                )
            vector = list(vector)
            vector[t.index] = value
            _set(out, t.path, vector)
        else:
            _set(out, t.path, value)
    return out
