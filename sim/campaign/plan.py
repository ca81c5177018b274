"""A campaign's spec (what is stored and compared on resume) and its cases.

Seeds (numpy ``SeedSequence``): the campaign seed ``S`` and the case index ``i`` give the
case's sequence ``SeedSequence(S, spawn_key=(i,))``, which spawns two children: the first
draws the case's random parameter values, the second gives the case's own 63-bit seed
(``generate_state(1, uint64) >> 1``), handed to the case runner (the physics runner puts
it in ``scene.seed``). So case ``i`` depends on ``(S, i)`` and the spec alone — never on
``--runs``, the workers or the order cases finish in — and any case can be re-run alone.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from sim.campaign.dispersion import Dispersion, case_values, grid_shape, parse_all
from sim.campaign.scene_paths import Target, overrides_for, resolve

DEFAULT_RUNNER = "sim.campaign.runners:physics_case"
SPEC_VERSION = 1


class CampaignSpec(BaseModel):
    """Everything that decides the cases (not how they are executed). Stored as
    ``campaign.json``; a rerun into the same folder must give the same spec."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    version: int = SPEC_VERSION
    scene: str = Field(description="scene name or path as given")
    scene_sha256: str = Field(description="hash of the scene's raw table (file contents)")
    scene_table: dict[str, Any] = Field(description="the scene's raw TOML table")
    base_overrides: dict[str, Any] = Field(default_factory=dict)
    vary: list[str] = Field(default_factory=list, description="canonical --vary specs")
    runs: int = Field(ge=1, le=10_000_000)
    seed: int = Field(ge=0)
    runner: str = DEFAULT_RUNNER

    def dispersions(self) -> list[Dispersion]:
        return parse_all(self.vary)

    def comparable(self) -> dict[str, Any]:
        """The fields compared on resume (the table is covered by its hash)."""
        return self.model_dump(exclude={"scene_table"})


def table_sha256(table: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(table, sort_keys=True).encode()).hexdigest()


def merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """Nested tables merged, ``override`` winning (as ``sim.scenes.loader`` merges)."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def case_seeds(seed: int, index: int) -> tuple[np.random.SeedSequence, int]:
    """(sequence for the parameter draws, the case's own seed) of case ``index``."""
    params_ss, case_ss = np.random.SeedSequence(seed, spawn_key=(index,)).spawn(2)
    return params_ss, int(case_ss.generate_state(1, np.uint64)[0] >> np.uint64(1))


@dataclass(frozen=True)
class Case:
    """One case: index, own seed, varied values (by name), scene overrides."""

    index: int
    seed: int
    params: dict[str, Any]
    overrides: dict[str, Any]


class Plan:
    """The cases of a spec, computed on demand (case ``i`` from ``(seed, i)``)."""

    def __init__(self, spec: CampaignSpec) -> None:
        from sim.scenes.schema import Scene

        self.spec = spec
        self.dispersions = spec.dispersions()
        self.targets: list[Target] = [resolve(d.name) for d in self.dispersions]
        base_table = merge(spec.scene_table, spec.base_overrides)
        self.base_dump = Scene.model_validate(base_table).model_dump(mode="json")
        self.grid_points = int(np.prod(grid_shape(self.dispersions))) if self.dispersions else 1

    def case(self, index: int) -> Case:
        if not 0 <= index < self.spec.runs:
            raise ValueError(f"--case {index}: this campaign has cases 0..{self.spec.runs - 1}")
        params_ss, seed = case_seeds(self.spec.seed, index)
        values = case_values(self.dispersions, index, np.random.default_rng(params_ss))
        varied = overrides_for(self.targets, values, self.base_dump)
        return Case(index, seed, values, merge(self.spec.base_overrides, varied))

    def check(self) -> None:
        """Validate the scene at probe values before anything runs: every choice value and
        grid point, the middle of a uniform, the mean of a normal (the other names at their
        middle). A wrong field type or a value outside the schema's bounds is a
        ``ValueError`` naming the varied name and the value. (Random draws that leave the
        schema's bounds are not refused here: those cases are recorded as ``invalid``.)"""
        from pydantic import ValidationError

        from sim.scenes.schema import Scene

        middle = {d.name: _probes(d)[0] for d in self.dispersions}
        for d in self.dispersions:
            for value in _probes(d):
                values = {**middle, d.name: value}
                varied = overrides_for(self.targets, values, self.base_dump)
                table = merge(merge(self.spec.scene_table, self.spec.base_overrides), varied)
                try:
                    Scene.model_validate(table)
                except ValidationError as error:
                    raise ValueError(
                        f"--vary {d.canonical()!r}: the value {value!r} gives an invalid "
                        f"scene: {error}"
                    ) from None


def _probes(d: Dispersion) -> list[Any]:
    from sim.campaign.dispersion import Choice, Grid, Normal, Uniform

    dist = d.dist
    if isinstance(dist, Uniform):
        return [0.5 * (dist.low + dist.high)]
    if isinstance(dist, Normal):
        return [dist.mu]
    if isinstance(dist, Choice):
        return list(dist.values)
    assert isinstance(dist, Grid)
    return dist.points()
