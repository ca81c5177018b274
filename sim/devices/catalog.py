"""The simulator's side of the device registry (``drivers.registry.DEVICES``): each
device's emulator, bound by the name the registry declares, and the device-side endpoint
of its wire.

``emulator_class(spec)`` imports ``"module:attribute"``; ``make_emulator(spec, plant,
unit, node)`` calls it as ``factory(plant)`` (``factory(plant, unit)`` for a multi-unit
kind, whose unit index is also its CAN node: the wheel axis) and sets the CAN node;
``make_endpoint`` puts the emulator on its wire: ``cobs`` → ``CobsEndpoint``, ``kiss`` →
``KissEndpoint``, ``can`` → ``CanEndpoint`` with the codec of the device's DBC.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from functools import cache
from typing import Any

from drivers.registry import DeviceSpec
from sim.devices.endpoints import CanEndpoint, CobsEndpoint, KissEndpoint
from sim.devices.faults import FaultConfig


@cache
def emulator_class(spec: DeviceSpec) -> Callable[..., Any]:
    """The emulator factory ``spec.emulator`` names (ValueError naming it if absent)."""
    module, _, attr = spec.emulator.partition(":")
    try:
        factory: Callable[..., Any] = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as error:
        raise ValueError(
            f"device {spec.name!r}: emulator {spec.emulator!r} not found ({error})"
        ) from None
    return factory


def make_emulator(spec: DeviceSpec, plant: Any, unit: int = 0, node: int | None = None) -> Any:
    """Emulator of unit ``unit`` of ``spec`` on ``plant`` (a single-unit CAN device:
    answering ``node``, default the emulator's own; a multi-unit kind answers on its unit
    index)."""
    factory = emulator_class(spec)
    emu = factory(plant, unit) if spec.units > 1 else factory(plant)
    if node is not None and not spec.serial and spec.units == 1:
        emu.node = node
    return emu


def make_endpoint(
    spec: DeviceSpec,
    wire: Any,
    emulator: Any,
    faults: FaultConfig | None = None,
    clock: Callable[[], float] | None = None,
) -> Any:
    """The device-side endpoint of ``emulator`` on ``wire`` (a byte stream or CAN node)."""
    if spec.wire == "cobs":
        return CobsEndpoint(wire, emulator, faults, clock)
    if spec.wire == "kiss":
        return KissEndpoint(wire, emulator, faults, clock)
    assert spec.codec is not None
    return CanEndpoint(wire, emulator, faults, clock, codec=spec.codec())


__all__ = ["emulator_class", "make_emulator", "make_endpoint"]
