"""The flight composition root (DESIGN.md): the only place in ``fsw`` that imports
``drivers``. ``FlightConfig`` (TOML), ``build_module`` → ``FlightModule``, ``components()``
(core + apps, for the dictionary), the app registry (``apps``: ``APPS``, ``register_app``)
and ``register_run`` (``bolas fsw run``, in ``cli``). Devices: ``drivers.registry``."""

from fsw.flight.config import FlightConfig
from fsw.flight.module import (
    FlightModule,
    build_module,
    components,
    critical_opcodes,
    device_names,
    memory_transports,
)

__all__ = [
    "FlightConfig",
    "FlightModule",
    "build_module",
    "components",
    "critical_opcodes",
    "device_names",
    "memory_transports",
]
