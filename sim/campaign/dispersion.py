"""Dispersion specs: ``NAME=uniform(low,high)``, ``normal(mu,sigma)``, ``choice(a,b,…)``,
``grid(start,stop,num)``.

``NAME`` is a dotted scene path (``target.mass_kg``, ``target.omega_T_deg_s[2]``) or an
alias (see ``sim.campaign.scene_paths.ALIASES``); this module only parses and samples, the
mapping onto the scene lives there.

* ``uniform(low, high)``: continuous uniform on ``[low, high)``, ``low < high``.
* ``normal(mu, sigma)``: Gaussian, ``sigma > 0`` (unbounded: values the scene rejects
  make that case ``invalid``, recorded like any other outcome).
* ``choice(a, b, …)``: one of the listed values with equal probability; numbers,
  ``true``/``false`` or words/quoted strings (``choice(rk4, implicit_euler)``).
* ``grid(start, stop, num)``: ``num >= 2`` evenly spaced values, ends included
  (``numpy.linspace``). Grids are not random: the grids of a campaign form a full
  factorial product of ``G`` points and case ``i`` takes point ``i mod G`` (last grid
  fastest), so ``--runs`` a multiple of ``G`` covers every point equally often.

Parsing is validated with pydantic; every error is a ``ValueError`` naming the spec and
what was expected, and nothing is sampled from a spec that failed.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

EXPECTED = (
    "NAME=uniform(low,high) | NAME=normal(mu,sigma) | NAME=choice(a,b,...) | "
    "NAME=grid(start,stop,num), NAME a dotted scene path such as target.mass_kg or "
    "target.omega_T_deg_s[2], or an alias"
)

_NAME = r"[A-Za-z_]\w*(?:\.[A-Za-z_]\w*|\[\d+\])*"
_SPEC = re.compile(rf"^\s*(?P<name>{_NAME})\s*=\s*(?P<kind>[A-Za-z_]\w*)\s*\((?P<args>.*)\)\s*$")
_WORD = re.compile(r"^[A-Za-z_][\w.\-]*$")

Scalar = bool | int | float | str


def _finite(value: float, what: str) -> float:
    if not math.isfinite(value):
        raise ValueError(f"{what} must be finite, got {value}")
    return value


class _Dist(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Uniform(_Dist):
    kind: Literal["uniform"] = "uniform"
    low: float
    high: float

    @model_validator(mode="after")
    def _ordered(self) -> Uniform:
        _finite(self.low, "low")
        _finite(self.high, "high")
        if not self.low < self.high:
            raise ValueError(f"uniform needs low < high, got low={self.low}, high={self.high}")
        return self

    def draw(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(self.low, self.high))


class Normal(_Dist):
    kind: Literal["normal"] = "normal"
    mu: float
    sigma: float = Field(gt=0.0)

    @model_validator(mode="after")
    def _finite_args(self) -> Normal:
        _finite(self.mu, "mu")
        _finite(self.sigma, "sigma")
        return self

    def draw(self, rng: np.random.Generator) -> float:
        return float(rng.normal(self.mu, self.sigma))


class Choice(_Dist):
    kind: Literal["choice"] = "choice"
    values: list[Scalar] = Field(min_length=1)

    @field_validator("values")
    @classmethod
    def _finite_values(cls, values: list[Scalar]) -> list[Scalar]:
        for v in values:
            if isinstance(v, float):
                _finite(v, "every choice value")
        return values

    def draw(self, rng: np.random.Generator) -> Scalar:
        return self.values[int(rng.integers(len(self.values)))]


class Grid(_Dist):
    kind: Literal["grid"] = "grid"
    start: float
    stop: float
    num: int = Field(ge=2, le=100000)

    @model_validator(mode="after")
    def _finite_ends(self) -> Grid:
        _finite(self.start, "start")
        _finite(self.stop, "stop")
        if self.start == self.stop:
            raise ValueError(f"grid needs start != stop, got {self.start} twice")
        return self

    def points(self) -> list[float]:
        return [float(v) for v in np.linspace(self.start, self.stop, self.num)]


Distribution = Annotated[Uniform | Normal | Choice | Grid, Field(discriminator="kind")]
_FIELDS: dict[str, tuple[str, ...]] = {
    "uniform": ("low", "high"),
    "normal": ("mu", "sigma"),
    "grid": ("start", "stop", "num"),
}
_MODELS: dict[str, type[_Dist]] = {"uniform": Uniform, "normal": Normal, "grid": Grid}


class Dispersion(BaseModel):
    """One varied parameter: the name as the user wrote it and its distribution."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    dist: Distribution

    @property
    def is_grid(self) -> bool:
        return isinstance(self.dist, Grid)

    def canonical(self) -> str:
        """Normalised text (``name=kind(args)``) used to compare campaign specs."""
        d = self.dist
        args: list[Scalar]
        if isinstance(d, Uniform):
            args = [d.low, d.high]
        elif isinstance(d, Normal):
            args = [d.mu, d.sigma]
        elif isinstance(d, Choice):
            args = list(d.values)
        else:
            args = [d.start, d.stop, d.num]
        return f"{self.name}={d.kind}({','.join(_render(a) for a in args)})"


def _render(value: Scalar) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return repr(value)
    return repr(value)


def _arg(text: str, spec: str) -> Scalar:
    """One argument: a number, true/false, a quoted string or a bare word."""
    t = text.strip()
    if not t:
        raise ValueError(f"--vary {spec!r}: empty argument; expected {EXPECTED}")
    if len(t) >= 2 and t[0] == t[-1] and t[0] in "'\"":
        return t[1:-1]
    low = t.lower()
    if low in ("true", "false"):
        return low == "true"
    try:
        return int(t)
    except ValueError:
        pass
    try:
        return float(t)
    except ValueError:
        pass
    if _WORD.match(t):
        return t
    raise ValueError(f"--vary {spec!r}: argument {t!r} is not a number or a word")


def parse(spec: str) -> Dispersion:
    """Parse one ``--vary`` spec. Raises ``ValueError`` naming the spec and the expectation."""
    if not isinstance(spec, str):
        raise ValueError(f"--vary: expected a string, got {spec!r}")
    m = _SPEC.match(spec)
    if m is None:
        raise ValueError(f"--vary {spec!r}: not understood; expected {EXPECTED}")
    name, kind, body = m["name"], m["kind"].lower(), m["args"]
    args = [_arg(a, spec) for a in body.split(",")] if body.strip() else []
    try:
        if kind == "choice":
            dist: _Dist = Choice(values=args)
        elif kind in _MODELS:
            names = _FIELDS[kind]
            if len(args) != len(names):
                raise ValueError(
                    f"--vary {spec!r}: {kind} takes {len(names)} arguments "
                    f"({', '.join(names)}), got {len(args)}"
                )
            for field, value in zip(names, args, strict=True):
                if isinstance(value, bool | str):
                    raise ValueError(
                        f"--vary {spec!r}: {kind} argument {field} must be a number, got {value!r}"
                    )
            dist = _MODELS[kind](**dict(zip(names, args, strict=True)))
        else:
            raise ValueError(
                f"--vary {spec!r}: unknown distribution {kind!r}; expected uniform, normal, "
                "choice or grid"
            )
    except ValidationError as error:
        problems = "; ".join(
            f"{'.'.join(str(p) for p in e['loc']) or kind}: {e['msg']}" for e in error.errors()
        )
        raise ValueError(f"--vary {spec!r}: {problems}") from None
    return Dispersion(name=name, dist=dist)


def parse_all(specs: list[str]) -> list[Dispersion]:
    """Parse every spec; a name given twice is refused."""
    out = [parse(s) for s in specs]
    seen: dict[str, str] = {}
    for s, d in zip(specs, out, strict=True):
        if d.name in seen:
            raise ValueError(f"--vary {s!r}: {d.name} is already varied by {seen[d.name]!r}")
        seen[d.name] = s
    return out


def grid_shape(dispersions: list[Dispersion]) -> tuple[int, ...]:
    """Sizes of the grids, in spec order (empty: no grid)."""
    return tuple(d.dist.num for d in dispersions if isinstance(d.dist, Grid))


def case_values(
    dispersions: list[Dispersion], index: int, rng: np.random.Generator
) -> dict[str, Any]:
    """Parameter values of case ``index``: grid points from the index, random draws from
    ``rng`` in spec order (so the values are a function of the spec, the index and the
    generator's seed alone)."""
    shape = grid_shape(dispersions)
    point = np.unravel_index(index % math.prod(shape), shape) if shape else ()
    values: dict[str, Any] = {}
    g = 0
    for d in dispersions:
        if isinstance(d.dist, Grid):
            values[d.name] = d.dist.points()[int(point[g])]
            g += 1
        else:
            values[d.name] = d.dist.draw(rng)
    return values
