"""Every driver offers every method of its hal protocol with the same parameters, and the
transports satisfy the hal transport protocols (structural typing, checked here)."""

from __future__ import annotations

import inspect

import pytest

from drivers.devices import (
    BatteryDriver,
    ImuDriver,
    MagnetorquerDriver,
    NozzleDriver,
    RadioDriver,
    ReactionWheelDriver,
    ValveDriver,
    VisionDriver,
)
from drivers.transports import (
    FdByteStream,
    MemoryByteStream,
    MemoryCanBus,
    PythonCanBus,
    SerialByteStream,
)
from hal import devices as hd
from hal.devices.base import Reading
from hal.health import Fault
from hal.transport import ByteStream, CanBus, CanFilter, CanFrame

PAIRS = [
    (hd.VisionBoard, VisionDriver),
    (hd.UhfRadio, RadioDriver),
    (hd.NozzleChip, NozzleDriver),
    (hd.ReactionWheel, ReactionWheelDriver),
    (hd.Battery, BatteryDriver),
    (hd.InflatableValve, ValveDriver),
    (hd.Imu, ImuDriver),
    (hd.Magnetorquers, MagnetorquerDriver),
]


def _members(proto: type) -> dict[str, object]:
    out = {}
    for klass in proto.__mro__:
        for name, value in vars(klass).items():
            if not name.startswith("_") and (callable(value) or isinstance(value, property)):
                out.setdefault(name, value)
    return out


@pytest.mark.parametrize(("proto", "driver"), PAIRS, ids=lambda x: x.__name__)
def test_driver_implements_its_protocol(proto: type, driver: type) -> None:
    """Same method names and parameter names as the hal protocol (and a ``health``)."""
    for name, member in _members(proto).items():
        assert hasattr(driver, name), f"{driver.__name__} lacks {name}"
        if isinstance(member, property):
            continue
        want = list(inspect.signature(member).parameters)  # type: ignore[arg-type]
        got = list(inspect.signature(getattr(driver, name)).parameters)
        assert got == want, f"{driver.__name__}.{name}{got} != protocol {want}"


@pytest.mark.parametrize(
    ("cls", "proto"),
    [
        (MemoryByteStream, ByteStream),
        (SerialByteStream, ByteStream),
        (FdByteStream, ByteStream),
        (MemoryCanBus, CanBus),
        (PythonCanBus, CanBus),
    ],
    ids=lambda x: x.__name__,
)
def test_transports_have_the_protocol_methods(cls: type, proto: type) -> None:
    """Each transport class has every method of its hal protocol."""
    for name in ("write", "read", "flush", "discard_input", "close", "send", "receive"):
        if hasattr(proto, name):
            assert callable(getattr(cls, name, None)), f"{cls.__name__} lacks {name}"


def test_readings_default_to_nothing_usable() -> None:
    """A reading built only with a time and valid=False carries NaN values, so nothing
    numeric can be mistaken for a measurement."""
    r = hd.ImuReading(t_s=1.0, valid=False, fault=Fault.TIMEOUT)
    assert isinstance(r, Reading)
    assert all(v != v for v in r.w_B_radps) and r.temperature_k != r.temperature_k
    w = hd.WheelTelemetry(t_s=0.0, valid=False)
    assert w.speed_radps != w.speed_radps


def test_can_filter_semantics() -> None:
    """Mask compare on the identifier; ``extended`` restricts the id type when given."""
    f = CanFilter(0x110, 0x7F0)
    assert f.matches(CanFrame(0x11F, b"")) and not f.matches(CanFrame(0x120, b""))
    assert not CanFilter(0x110, 0x7F0, extended=True).matches(CanFrame(0x110, b""))
