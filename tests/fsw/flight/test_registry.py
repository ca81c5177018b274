"""The device and app registries: one declaration reaches every composition root.

A device added to ``drivers.registry`` (here a second IMU on CAN node 5) is emulated by
the in-memory rig, configured by ``FlightConfig``, driven by ``build_module`` and served
by the HIL bench's configuration, with no other file touched; an app added to
``fsw.flight.apps`` is built and scheduled when the flight configuration enables it.
"""

from __future__ import annotations

import inspect
from collections.abc import Iterator

import numpy as np
import pytest
from pydantic import ValidationError

from drivers.can.codec import default_codec
from drivers.devices import ImuDriver
from drivers.registry import (
    DEVICES,
    CanDevice,
    DeviceSpec,
    register_device,
    unregister_device,
)
from fsw.core.component import Component
from fsw.core.telemetry import TelemetrySpec, TlmType
from fsw.flight import FlightConfig, build_module, components, memory_transports
from fsw.flight.apps import APPS, AppSpec, register_app, unregister_app
from hal.devices import Imu
from sim.bench.config import BenchConfig, can_devices
from sim.devices.catalog import emulator_class
from sim.devices.plant import StandalonePlant
from sim.devices.rig import InMemoryRig

KEY = bytes(range(32))
AUX = DeviceSpec("imu_aux", Imu, ImuDriver, "can", CanDevice, "sim.devices.imu:ImuEmulator",
                 "second IMU (test)", codec=default_codec, optional=True,
                 defaults=(("node", 5),))  # fmt: skip


class AuxRate(Component):
    """Test app: publishes the rate magnitude the auxiliary IMU reads."""

    NAME = "aux_rate"
    ID = 0x6E
    RATE = TelemetrySpec(1, TlmType.F64, "rad/s", "auxiliary IMU rate magnitude")

    def __init__(self, core, imu) -> None:
        super().__init__(core.services)
        self.imu = imu

    def step(self) -> None:
        r = self.imu.read()
        if r.valid:
            self.set_tlm(self.RATE, float(np.linalg.norm(r.w_B_radps)))


@pytest.fixture
def aux() -> Iterator[None]:
    register_device(AUX)
    register_app(AppSpec("aux_rate", AuxRate, lambda c: AuxRate(c.core, c.devices.imu_aux),
                         group="fast", priority=90))  # fmt: skip
    try:
        yield
    finally:
        unregister_app("aux_rate")
        unregister_device("imu_aux")


def test_an_added_device_reaches_every_root(aux: None) -> None:
    """Rig, flight configuration, flight module, app and bench all pick up ``imu_aux``:
    its reading over its own CAN node equals the plant's rate."""
    plant = StandalonePlant()
    plant.w_B = np.array([0.03, -0.04, 0.0])
    rig = InMemoryRig(plant, optional=("imu_aux",))
    assert rig.imu_aux.node == 5 and rig.endpoints["imu_aux"].device is rig.imu_aux
    config = FlightConfig.model_validate({"devices": {"imu_aux": {"bus": "memory", "node": 5}}})
    module = build_module(config, memory_transports(rig), key=KEY)
    assert isinstance(module.devices["imu_aux"], ImuDriver)
    for _ in range(3):
        module.step()
    assert module.telemetry()["aux_rate.RATE"] == pytest.approx(0.05, abs=2e-3)
    assert "aux_rate" in module.core.scheduler.tasks
    assert AuxRate in components()
    assert "imu_aux" in can_devices()
    bench = BenchConfig.model_validate({"can": {"c": {"devices": ["imu_aux"], "bus": {
        "interface": "virtual", "channel": "x", "bitrate": 1_000_000}}}})  # fmt: skip
    assert bench.devices() == ["imu_aux"]


def test_the_configuration_chooses_the_app_set() -> None:
    """Without disposal enabled no disposal app is built or scheduled; capture without
    swarm, an unknown app, or a group for an app that is not enabled are refused."""
    rig = InMemoryRig(StandalonePlant())
    names = [n for n in APPS if n != "disposal"]
    m = build_module(FlightConfig.model_validate({"apps": {"enabled": names}}),
                     memory_transports(rig), key=KEY)  # fmt: skip
    assert set(m.apps) == set(names) and "disposal" not in m.core.scheduler.tasks
    assert not any(k.startswith("disposal.") for k in m.telemetry())
    with pytest.raises(ValidationError, match=r"'crawl' needs \['swarm'\]"):
        FlightConfig.model_validate({"apps": {"enabled": [n for n in names if n != "swarm"]}})
    with pytest.raises(ValidationError, match=r"unknown app.*'dance'"):
        FlightConfig.model_validate({"apps": {"enabled": ["dance"]}})
    with pytest.raises(ValidationError, match=r"apps.groups: \['disposal'\]"):
        FlightConfig.model_validate({"apps": {"enabled": names, "groups": {"disposal": "fast"}}})


def test_bad_device_declarations_and_configs_are_refused() -> None:
    """A config field no driver keyword takes, a taken name, an unknown device in the
    configuration: errors that name it."""

    class Bad(CanDevice):
        gain: float = 1.0

    with pytest.raises(ValueError, match=r"\['gain'\] are no keyword of ImuDriver"):
        register_device(DeviceSpec("imu_bad", Imu, ImuDriver, "can", Bad, "x:y", "",
                                   codec=default_codec))  # fmt: skip
    with pytest.raises(ValueError, match=r"\['wheel1'\] already registered"):
        register_device(DeviceSpec("wheel1", Imu, ImuDriver, "can", CanDevice, "x:y", "",
                                   codec=default_codec))  # fmt: skip
    assert "imu_bad" not in DEVICES and "wheel1" not in DEVICES
    with pytest.raises(ValidationError, match=r"unknown device\(s\) \['laser'\]"):
        FlightConfig.model_validate({"devices": {"laser": {"bus": "memory"}}})
    with pytest.raises(ValidationError, match=r"devices.imu: node: Input should be less"):
        FlightConfig.model_validate({"devices": {"imu": {"bus": "memory", "node": 16}}})


@pytest.mark.parametrize("name", list(DEVICES))
def test_each_registered_device_is_whole(name: str) -> None:
    """Its driver has every method of its hal interface; its emulator resolves; on CAN,
    the emulator's requests and the driver's replies are messages of its DBC."""
    spec = DEVICES[name]
    methods = [m for m, v in vars(spec.hal).items() if inspect.isfunction(v) and m[0] != "_"]
    assert methods and all(callable(getattr(spec.driver, m, None)) for m in methods)
    emu = emulator_class(spec)
    if not spec.serial:
        assert spec.codec is not None
        messages = {m.name for m in spec.codec().db.messages}
        assert set(emu.REQUESTS) <= messages  # type: ignore[attr-defined]
        assert set(spec.driver.REPLIES) <= messages  # type: ignore[attr-defined]
