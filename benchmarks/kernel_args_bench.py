"""How to hand named structures to numba kernels: positional arrays vs a NamedTuple of
arrays vs a structref vs a jitclass, on the plant's hot pattern (a tether-segment force
pass over P points, called with a small ``nsteps`` many times as ``run.step`` is).

    .venv/bin/python benchmarks/kernel_args_bench.py [--points 200] [--steps 20] [--calls 2000]

Prints JSON: per variant, the compile time of the first call (s), µs per call and ns per
point-step (best of 5 batches), and whether the result equals the positional one bit for
bit. Figures are recorded in benchmarks/physics.md.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from typing import Any, NamedTuple

import numpy as np
from numba import float64, int64, njit
from numba.core import types
from numba.experimental import jitclass, structref


@njit(cache=False, inline="always")
def _segment_pass(mass, parent, l0, k, x, v, F, h):
    F[:] = 0.0
    for i in range(1, x.shape[0]):
        p = parent[i]
        rx, ry, rz = x[i, 0] - x[p, 0], x[i, 1] - x[p, 1], x[i, 2] - x[p, 2]
        ln = math.sqrt(rx * rx + ry * ry + rz * rz)
        ext = ln - l0[i]
        if ext > 0.0:
            t = k[i] * ext / ln
            F[p, 0] += t * rx
            F[p, 1] += t * ry
            F[p, 2] += t * rz
            F[i, 0] -= t * rx
            F[i, 1] -= t * ry
            F[i, 2] -= t * rz
    for i in range(x.shape[0]):
        im = h / mass[i]
        for a in range(3):
            v[i, a] += im * F[i, a]
            x[i, a] += h * v[i, a]


@njit(cache=False)
def positional(mass, parent, l0, k, x, v, F, h, n):
    for _ in range(n):
        _segment_pass(mass, parent, l0, k, x, v, F, h)


class M(NamedTuple):
    mass: Any
    parent: Any
    l0: Any
    k: Any


class D(NamedTuple):
    x: Any
    v: Any
    F: Any


@njit(cache=False)
def named(m, d, h, n):
    for _ in range(n):
        _segment_pass(m.mass, m.parent, m.l0, m.k, d.x, d.v, d.F, h)


@structref.register
class _ModelType(types.StructRef):
    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class SModel(structref.StructRefProxy):
    def __new__(cls, mass, parent, l0, k):
        return structref.StructRefProxy.__new__(cls, mass, parent, l0, k)


structref.define_proxy(SModel, _ModelType, ["mass", "parent", "l0", "k"])


@njit(cache=False)
def struct(m, d, h, n):
    for _ in range(n):
        _segment_pass(m.mass, m.parent, m.l0, m.k, d.x, d.v, d.F, h)


@jitclass([("mass", float64[:]), ("parent", int64[:]), ("l0", float64[:]), ("k", float64[:])])
class JModel:
    def __init__(self, mass, parent, l0, k):
        self.mass, self.parent, self.l0, self.k = mass, parent, l0, k


@njit(cache=False)
def jit(m, d, h, n):
    for _ in range(n):
        _segment_pass(m.mass, m.parent, m.l0, m.k, d.x, d.v, d.F, h)


def _problem(P: int) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    parent = np.arange(-1, P - 1, dtype=np.int64)
    mass = np.full(P, 1e-3)
    l0 = np.full(P, 0.01)
    k = np.full(P, 3e3)
    x = np.zeros((P, 3))
    x[:, 0] = 0.0101 * np.arange(P)
    return (mass, parent, l0, k), (x, np.zeros((P, 3)), np.zeros((P, 3)))


def _bench(call, calls: int) -> float:
    best = math.inf
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(calls):
            call()
        best = min(best, (time.perf_counter() - t0) / calls)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--points", type=int, default=200)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--calls", type=int, default=2000)
    a = ap.parse_args()
    h, n = 1e-6, a.steps
    out: dict[str, Any] = {"points": a.points, "steps_per_call": n}
    ref_x = None
    variants = {
        "positional": lambda mm, dd: lambda: positional(*mm, *dd, h, n),
        "namedtuple": lambda mm, dd: lambda: named(M(*mm), D(*dd), h, n),
        "structref": lambda mm, dd: (lambda s, d: lambda: struct(s, d, h, n))(SModel(*mm), D(*dd)),
        "jitclass": lambda mm, dd: (lambda j, d: lambda: jit(j, d, h, n))(JModel(*mm), D(*dd)),
    }
    for name, make in variants.items():
        mm, dd = _problem(a.points)
        call = make(mm, dd)
        t0 = time.perf_counter()
        call()
        compile_s = time.perf_counter() - t0
        mm, dd = _problem(a.points)
        call = make(mm, dd)
        for _ in range(50):
            call()
        x = dd[0].copy()
        if ref_x is None:
            ref_x = x
        per_call = _bench(call, a.calls)
        out[name] = {
            "compile_s": compile_s,
            "us_per_call": 1e6 * per_call,
            "ns_per_point_step": 1e9 * per_call / (n * a.points),
            "bit_identical": bool(np.array_equal(x, ref_x)),
        }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
