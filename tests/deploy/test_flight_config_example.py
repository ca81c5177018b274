"""deploy/flight.example.toml agrees with the schemas that exist in the flight code.

There is no single flight-configuration schema yet (``bolas fsw run`` lands later); the
example is written in the obvious layout and each section is checked against the model
or function it configures: ``[core]`` validates as ``fsw.core.executive.CoreConfig``,
every ``[can.*]`` as ``drivers.transports.can_bus.CanBusConfig`` (and opens as a python-can
bus once its interface is swapped for the in-process ``virtual`` one), every
``[serial.*]`` binds to ``SerialByteStream.open(url, baudrate)`` with a standard baud
rate, ``[link]`` builds a ``drivers.link.LinkPolicy``, each device names an existing port
or bus, a CAN node in 0..15 (DBC addressing, drivers/can/codec.py) and only keyword
arguments its driver accepts. When the flight main's schema lands it should validate
this file as a whole.
"""

from __future__ import annotations

import inspect
import tomllib
from pathlib import Path
from typing import Any

import pytest
import serial

from drivers import devices
from drivers.link import LinkPolicy
from drivers.transports.can_bus import CanBusConfig, PythonCanBus
from drivers.transports.serial_port import SerialByteStream
from fsw.core.executive import CoreConfig

EXAMPLE = Path(__file__).resolve().parents[2] / "deploy" / "flight.example.toml"

#: example device table -> driver class (drivers/devices)
DRIVERS: dict[str, type] = {
    "vision": devices.VisionDriver,
    "radio": devices.RadioDriver,
    "wheels": devices.ReactionWheelDriver,
    "battery": devices.BatteryDriver,
    "valve": devices.ValveDriver,
    "nozzle": devices.NozzleDriver,
    "imu": devices.ImuDriver,
    "magnetorquer": devices.MagnetorquerDriver,
}


@pytest.fixture(scope="module")
def config() -> dict[str, Any]:
    return tomllib.loads(EXAMPLE.read_text())


def test_core_section_is_a_core_config(config: dict[str, Any]) -> None:
    """[core] validates as CoreConfig; module id 1..3 (SPEC: modules are numbered 1, 2, 3)."""
    core = CoreConfig.model_validate(config["core"])
    assert core.module_id in (1, 2, 3)
    assert core.scheduler.base_rate_hz == 50.0


def test_key_file_is_outside_the_repository_and_matches_the_module(
    config: dict[str, Any],
) -> None:
    """The key file is an absolute path outside any checkout, named module_<m>.key as
    drivers.ccsds.keys.key_file_name(m) (the name `bolas ground keygen` writes)."""
    from drivers.ccsds.keys import key_file_name

    path = Path(config["keys"]["key_file"])
    assert path.is_absolute()
    assert path.name == key_file_name(config["core"]["module_id"])
    assert not str(path).startswith(str(EXAMPLE.parents[1]))


def test_can_sections_validate_and_open(config: dict[str, Any]) -> None:
    """Each [can.*] is a CanBusConfig; with interface 'virtual' python-can opens it, so the
    remaining options (fd, bit rates, channel) are ones python-can accepts."""
    assert config["can"], "no CAN bus in the example"
    for name, table in config["can"].items():
        cfg = CanBusConfig.model_validate(table)
        assert cfg.interface == "socketcan" and cfg.channel == name
        assert cfg.fd, "IMU_TLM is 32 bytes: the bus must be CAN FD"
        virtual = cfg.model_copy(update={"interface": "virtual", "channel": f"example-{name}"})
        bus = PythonCanBus.open(virtual)
        bus.close()


def test_serial_sections_bind_to_the_serial_transport(config: dict[str, Any]) -> None:
    """Each [serial.*] gives SerialByteStream.open exactly its arguments: a /dev path and
    a baud rate from pyserial's standard list."""
    sig = inspect.signature(SerialByteStream.open)
    for name, table in config["serial"].items():
        sig.bind(**table)
        assert table["url"].startswith("/dev/"), name
        assert table["baudrate"] in serial.Serial.BAUDRATES, (name, table["baudrate"])


def test_link_section_is_a_link_policy(config: dict[str, Any]) -> None:
    """[link] builds a LinkPolicy (its own validation runs)."""
    LinkPolicy(**config["link"])


def test_devices_reference_ports_buses_and_driver_arguments(config: dict[str, Any]) -> None:
    """Every device names an existing port or bus; CAN nodes are 0..15 and distinct per
    device kind; extra keys are keyword arguments of the device's driver."""
    assert set(config["devices"]) == set(DRIVERS), "example and driver list differ"
    for name, table in config["devices"].items():
        table = dict(table)
        if "port" in table:
            assert table.pop("port") in config["serial"], name
        else:
            assert table.pop("bus") in config["can"], name
            nodes = table.pop("nodes", None) or [table.pop("node")]
            assert all(0 <= n <= 15 for n in nodes) and len(set(nodes)) == len(nodes), name
        params = inspect.signature(DRIVERS[name].__init__).parameters
        for key in table:
            assert key in params, f"{name}: {key!r} is not an argument of {DRIVERS[name]}"
