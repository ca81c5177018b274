"""The app registry: every flight app declared once, built by the composition root.

One :class:`AppSpec` per app: its name (the scheduler task and the ``[apps]`` name of the
flight configuration), its component class (for the dictionary), a ``build`` function
that makes it from an :class:`AppContext` (the core, the module's drivers by device name,
the packet link, the apps built before it), the apps it ``needs`` built first, its
default rate group and its scheduling priority (lower runs first within a frame).

The flight configuration chooses the app set (``[apps] enabled``) and may move an app to
another rate group (``[apps.groups]``). A mission's own app is added with
:func:`register_app` (``docs/guides/add-an-app.md``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from drivers.registry import DeviceSet
from fsw.apps import (
    Adcs,
    CaptureSequencer,
    Comms,
    Crawl,
    Disposal,
    Power,
    Propulsion,
    Swarm,
)
from fsw.apps import Mapping as MappingApp
from fsw.core.component import Component
from fsw.core.executive import FlightCore


@dataclass
class AppContext:
    """What an app's ``build`` gets: ``devices`` (``drivers.registry.DeviceSet``: a driver,
    a tuple of them, or None for an absent optional device), ``link`` (the module's
    ``hal.packet_link.PacketLink``) and ``apps`` (those already built, by name)."""

    core: FlightCore
    devices: DeviceSet
    link: Any
    apps: dict[str, Component] = field(default_factory=dict)
    #: the swarm's crosslink key and window (``fsw.apps.swarm.CrosslinkSecurity``), or None
    crosslink_security: Any = None


@dataclass(frozen=True)
class AppSpec:
    """One app (see the module docstring)."""

    name: str
    component: type[Component]
    build: Callable[[AppContext], Component]
    group: str = "medium"
    priority: int = 100
    needs: tuple[str, ...] = ()
    description: str = ""


APPS: dict[str, AppSpec] = {}


def register_app(spec: AppSpec) -> AppSpec:
    """Add ``spec`` to :data:`APPS` (ValueError if the name is taken or a needed app is not
    registered before it). Apps are built in registration order."""
    if spec.name in APPS:
        raise ValueError(f"app {spec.name!r} is already registered")
    missing = [n for n in spec.needs if n not in APPS]
    if missing:
        raise ValueError(f"app {spec.name!r} needs {missing}: register those first")
    APPS[spec.name] = spec
    return spec


def unregister_app(name: str) -> None:
    """Remove an app added by :func:`register_app` (tests, tutorials)."""
    APPS.pop(name, None)


def _crawl(c: AppContext) -> Component:
    return Crawl(c.core, c.devices.gripper, c.apps["mapping"], c.apps["swarm"])  # type: ignore[arg-type]


def _capture(c: AppContext) -> Component:
    source = c.apps["crawl"] if "crawl" in c.apps else c.apps["mapping"]
    coverage = getattr(source, "team_coverage", None) or source.coverage  # type: ignore[attr-defined]
    return CaptureSequencer(
        c.core,
        c.apps["swarm"],  # type: ignore[arg-type]
        c.devices.tether,
        c.devices.gripper,
        coverage,
    )


# Built in this order; scheduled by priority (comms first: uplinked commands act in the
# frame they arrive; power and disposal at 1 Hz last).
for _spec in (
    AppSpec("swarm", Swarm, lambda c: Swarm(c.core, c.link, c.crosslink_security), priority=50,
            description="crosslink heartbeats and the modules' joint mode changes"),
    AppSpec("mapping", MappingApp, lambda c: MappingApp(c.core, c.devices.vision, c.link),
            priority=10, description="target pose and map from the vision board"),
    AppSpec("comms", Comms, lambda c: Comms(c.core, c.link), priority=0,
            description="telecommands in, housekeeping and events out"),
    AppSpec("crawl", Crawl, _crawl, priority=15, needs=("swarm", "mapping"),
            description="crawl over the target in MAPPING toward the map's frontier"),
    AppSpec("capture", CaptureSequencer, _capture, priority=20, needs=("swarm", "mapping"),
            description="approach, latch, map, dispose: the mission sequence"),
    AppSpec("adcs", Adcs,
            lambda c: Adcs(c.core, c.devices.imu, c.devices.wheels, c.devices.magnetorquer),
            priority=30, description="attitude determination and control"),
    AppSpec("propulsion", Propulsion, lambda c: Propulsion(c.core, c.devices.nozzle),
            priority=40, description="cold-gas pulses and the propellant budget"),
    AppSpec("power", Power, lambda c: Power(c.core, c.devices.battery), group="slow",
            priority=60, description="battery state and load shedding"),
    AppSpec("disposal", Disposal, lambda c: Disposal(c.core, c.devices.valve, c.link),
            group="slow", priority=70, description="drag-device inflation (two-step arm)"),
):  # fmt: skip
    register_app(_spec)


def build_apps(
    core: FlightCore,
    devices: DeviceSet,
    link: Any,
    names: list[str],
    groups: dict[str, str],
    crosslink_security: Any = None,
) -> dict[str, Component]:
    """Build the apps ``names`` (in registry order), add each to ``core`` and schedule its
    ``step`` in ``groups[name]`` by priority; returns them by name, in schedule order.
    ``crosslink_security``: see :class:`AppContext`."""
    ctx = AppContext(core, devices, link, crosslink_security=crosslink_security)
    for name in names:
        ctx.apps[name] = APPS[name].build(ctx)
    order = sorted(names, key=lambda n: APPS[n].priority)
    for name in order:
        app = ctx.apps[name]
        core.add_component(app)
        step = app.step  # type: ignore[attr-defined]
        core.scheduler.add_task(name, step, groups[name], priority=APPS[name].priority,
                                restart="always")  # fmt: skip
    return {name: ctx.apps[name] for name in order}


__all__ = ["APPS", "AppContext", "AppSpec", "build_apps", "register_app", "unregister_app"]
