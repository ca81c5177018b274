"""What every emulator shares: the plant, lazy advancing to plant time, telemetry faults."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from sim.devices.plant import Plant


class Emulator:
    """Base of the emulators.

    ``advance()`` brings the device model from its last time to ``plant.t_s()``; the
    endpoints call it before answering a request, and the SITL should call it every plant
    step so that actuator outputs (zero-order holds) follow the device's own dynamics.
    ``telemetry_filter`` is set by the endpoint to apply the stuck/noise faults.

    Lock-step loop: ``prepare(dt)`` (actuators hold their mean output over the coming
    step), ``plant.step(dt)``, ``advance()``.
    """

    def __init__(self, plant: Plant) -> None:
        self.plant = plant
        self._t = plant.t_s()
        self.telemetry_filter: Callable[[dict[str, Any]], dict[str, Any]] = lambda d: d

    def advance(self) -> None:
        """Step the device model up to plant time."""
        t = self.plant.t_s()
        dt = t - self._t
        if dt > 0.0:
            self.step(self._t, dt)
            self._t = t

    def prepare(self, dt_s: float) -> None:
        """Set the plant inputs for the coming step of ``dt_s`` (override; default none)."""

    def step(self, t_s: float, dt_s: float) -> None:
        """Advance the device model from ``t_s`` by ``dt_s`` (override)."""
