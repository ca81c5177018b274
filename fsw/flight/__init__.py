"""The flight composition root (DESIGN.md): the only place in ``fsw`` that imports
``drivers``. ``FlightConfig`` (TOML), ``build_module`` → ``FlightModule``, ``components()``
(core + apps, for the dictionary) and ``register_run`` (``bolas fsw run``, in ``cli``)."""

from fsw.flight.config import FlightConfig
from fsw.flight.module import (
    DEVICE_NAMES,
    FlightModule,
    build_module,
    components,
    critical_opcodes,
    memory_transports,
)

__all__ = [
    "DEVICE_NAMES",
    "FlightConfig",
    "FlightModule",
    "build_module",
    "components",
    "critical_opcodes",
    "memory_transports",
]
