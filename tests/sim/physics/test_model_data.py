"""Model / Data split: the model is never written by a run, the data copies fully, the
actuator inputs live in the data."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim.physics import run
from sim.physics.compile import compile_scene
from sim.physics.model import Actuators, Data, KernelData
from sim.scenes import load_scene


def _arrays(obj: object) -> dict[str, np.ndarray]:
    out = {}
    for name in obj._fields if isinstance(obj, tuple) else []:  # type: ignore[attr-defined]
        val = getattr(obj, name)
        if isinstance(val, np.ndarray):
            out[name] = val
    return out


def test_data_copy_shares_no_array_with_the_original() -> None:
    """Every array of a copy — contact cache and actuator inputs included — is its own:
    writing the copy leaves the original untouched (the old ``State.copy`` shared the
    contact cache)."""
    _, data = compile_scene(load_scene("capture-spin", {"horizon_s": 0.01}))
    copy = data.copy()
    for name, a in _arrays(copy.kernel()).items():
        b = getattr(data.kernel(), name)
        assert not np.shares_memory(a, b), name
        before = b.copy()
        a[...] = 7
        assert np.array_equal(b, before), name
    assert copy.ccache is not data.ccache and copy.inputs is not data.inputs


def test_copy_check_sees_a_shared_array() -> None:
    """The check above fails on a copy that shares the contact cache."""
    _, data = compile_scene(load_scene("capture-spin", {"horizon_s": 0.01}))
    bad = dataclasses.replace(data.copy(), ccache=data.ccache)
    assert np.shares_memory(bad.ccache, data.ccache)


def test_a_run_never_writes_the_model() -> None:
    """Every model array is bit-identical after 400 contact steps."""
    model, data = compile_scene(load_scene("capture-spin", {"horizon_s": 0.01}))
    before = {n: a.copy() for n, a in _arrays(model.kernel).items()}
    run.step(model, data, 400)
    for name, a in _arrays(model.kernel).items():
        assert np.array_equal(a, before[name]), name


def test_actuator_inputs_in_the_data_drive_the_modules() -> None:
    """A thrust along +x of module 0 (forces.thrusters on) changes its momentum by F h n
    over n steps of a free, tether-less star (k = 0, elastic off): the input is read from
    ``Data.inputs``, not from the model."""
    scene = load_scene(
        "tether-free",
        {"forces": {"tether_elastic": False}, "modules": {"thrust_B_n": [1e-9, 0, 0]}},
    )
    model, data = compile_scene(scene)
    assert model.forces.thrust
    data.inputs = Actuators.zeros(model.n_modules)
    data.inputs.thrust_B[0] = (2.0, 0.0, 0.0)
    N = model.n_nodes
    p0 = model.mass[N] * data.v[N].copy()
    R = Rotation.from_quat(data.q[0]).as_matrix()
    n = 100
    run.step(model, data, n)
    dp = model.mass[N] * data.v[N] - p0
    expect = R @ np.array([2.0, 0.0, 0.0]) * model.dt_s * n
    # (the module turns by 4e-4 rad over the steps: its thrust direction with it)
    assert np.linalg.norm(dp - expect) <= 1e-3 * np.linalg.norm(expect)


def test_kernel_view_is_the_data_itself() -> None:
    """``Data.kernel()`` hands the kernels the data's own arrays (written in place)."""
    _, data = compile_scene(load_scene("tether-free"))
    kd = data.kernel()
    assert isinstance(kd, KernelData) and kd.x is data.x and kd.thrust_B is data.inputs.thrust_B
    assert isinstance(data, Data)


@pytest.mark.parametrize("field", ["x", "ccache", "latch"])
def test_copy_is_equal_before_it_diverges(field: str) -> None:
    _, data = compile_scene(load_scene("capture-still", {"horizon_s": 0.01}))
    assert np.array_equal(getattr(data.copy(), field), getattr(data, field))
