"""Components: declare commands, telemetry, events and parameters once, as a class.

A component (a core service or a flight app) is a class with a name, a component id
(1..255) and its declarations as class attributes::

    class Heater(Component):
        NAME = "heater"
        ID = 0x40

        TEMP = TelemetrySpec(1, TlmType.F64, "K", "panel temperature",
                             Limits(red_low=250.0, red_high=330.0))
        TOO_COLD = EventSpec(1, Severity.WARNING, "panel at {temp_k:.1f} K")
        SETPOINT = ParameterSpec(1, 290.0, ge=250.0, le=320.0, units="K")

        @command(1, SetPowerArgs)
        def set_power(self, args: SetPowerArgs) -> str:
            ...

Global ids are ``ID * 256 + local_id`` — declared, never derived from hashing — so
they are stable from build to build and the ground dictionary never drifts. Names are
``component.ATTRIBUTE``. Declarations are checked when the class is created (duplicate
local ids are an error at import time).

An instance is bound to the :class:`Services` of one flight instance (clock, event log,
telemetry store, parameter store): ``emit(EVENT, **fields)``, ``set_tlm(CHANNEL, v)``,
``param(PARAM)``.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, ClassVar

from fsw.core.clock import Clock, SimulatedClock
from fsw.core.commands import CommandSpec
from fsw.core.events import EventLog, EventRecord, EventSpec
from fsw.core.parameters import ParameterSpec, ParameterStore
from fsw.core.telemetry import Channel, TelemetrySpec, TelemetryStore


@dataclass(slots=True)
class Services:
    """The shared services of one flight instance that every component is bound to."""

    clock: Clock
    events: EventLog
    telemetry: TelemetryStore
    parameters: ParameterStore

    @classmethod
    def create(cls, clock: Clock | None = None, event_capacity: int = 1024) -> Services:
        """Fresh services on ``clock`` (default: a SimulatedClock at t = 0)."""
        clock = SimulatedClock() if clock is None else clock
        return cls(clock, EventLog(clock, event_capacity), TelemetryStore(clock), ParameterStore())


def global_id(component_id: int, local_id: int) -> int:
    """The dictionary id of a declaration: ``component_id * 256 + local_id``."""
    return (component_id << 8) | local_id


class Component:
    """Base class of every core service and flight app (see module docstring)."""

    NAME: ClassVar[str] = ""
    ID: ClassVar[int] = 0
    DESCRIPTION: ClassVar[str] = ""

    #: filled by ``__init_subclass__``: declarations by attribute name, in declaration order
    COMMANDS: ClassVar[dict[str, CommandSpec]] = {}
    TELEMETRY: ClassVar[dict[str, TelemetrySpec]] = {}
    EVENTS: ClassVar[dict[str, EventSpec]] = {}
    PARAMETERS: ClassVar[dict[str, ParameterSpec]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        commands: dict[str, CommandSpec] = {}
        telemetry: dict[str, TelemetrySpec] = {}
        events: dict[str, EventSpec] = {}
        parameters: dict[str, ParameterSpec] = {}
        for klass in reversed(cls.__mro__):
            for attr, value in vars(klass).items():
                spec = getattr(value, "__command_spec__", None)
                if isinstance(spec, CommandSpec):
                    commands[spec.name] = spec
                elif isinstance(value, TelemetrySpec):
                    telemetry[value.name or attr] = value
                elif isinstance(value, EventSpec):
                    events[value.name or attr] = value
                elif isinstance(value, ParameterSpec):
                    parameters[value.name or attr] = value
        for kind, table in (
            ("command", commands),
            ("telemetry", telemetry),
            ("event", events),
            ("parameter", parameters),
        ):
            seen: dict[int, str] = {}
            for name, spec in table.items():
                if spec.local_id in seen:
                    raise TypeError(
                        f"{cls.__name__}: {kind} {name} reuses local id {spec.local_id} "
                        f"of {seen[spec.local_id]}"
                    )
                seen[spec.local_id] = name
        cls.COMMANDS, cls.TELEMETRY, cls.EVENTS, cls.PARAMETERS = (
            commands,
            telemetry,
            events,
            parameters,
        )

    def __init__(
        self, services: Services | None = None, *, name: str | None = None, id: int | None = None
    ) -> None:
        self.name = name or self.NAME
        self.component_id = self.ID if id is None else id
        if not self.name:
            raise TypeError(f"{type(self).__name__}: a component needs a NAME")
        if not 1 <= self.component_id <= 255:
            raise ValueError(f"component {self.name}: id = {self.component_id!r}, expected 1..255")
        self.services = Services.create() if services is None else services
        self.clock = self.services.clock
        self._events = self.services.events
        self._channels: dict[str, Channel] = {}
        for attr, tspec in self.TELEMETRY.items():
            self._channels[attr] = self.services.telemetry.register(
                self.gid(tspec), f"{self.name}.{attr}", tspec
            )
        for attr, pspec in self.PARAMETERS.items():
            self.services.parameters.register(self.gid(pspec), f"{self.name}.{attr}", pspec)

    # ------------------------------------------------------------------ helpers
    def gid(self, spec: CommandSpec | TelemetrySpec | EventSpec | ParameterSpec) -> int:
        """Global id of one of this component's declarations."""
        return global_id(self.component_id, spec.local_id)

    def emit(self, spec: EventSpec, **fields: Any) -> EventRecord:
        """Log one of this component's events with its format fields."""
        return self._events.emit(self.gid(spec), spec, self.name, **fields)

    def channel(self, spec: TelemetrySpec) -> Channel:
        """The channel object of one of this component's telemetry declarations."""
        return self._channels[spec.name]

    def set_tlm(self, spec: TelemetrySpec, value: Any) -> None:
        """Write one of this component's telemetry channels."""
        self._channels[spec.name].set(value)

    def param(self, spec: ParameterSpec) -> Any:
        """Current value of one of this component's parameters.

        Read through the store's live view (``ParameterStore.live_values``) with the
        parameter's full name cached per spec name: the value ``parameters.get`` gives,
        without building the name and checking it on every call (apps read their
        parameters every frame). Anything not found takes the store's own path, which
        raises its usual error."""
        try:
            return self._param_view[self._param_keys[spec.name]]
        except (AttributeError, KeyError):
            return self._param_slow(spec)

    def _param_slow(self, spec: ParameterSpec) -> Any:
        store = self.services.parameters
        name = f"{self.name}.{spec.name}"
        value = store.get(name)  # raises for an unknown parameter: nothing cached then
        if getattr(self, "_param_store", None) is not store:
            self._param_store = store
            self._param_view = store.live_values()
            self._param_keys: dict[str, str] = {}
        self._param_keys[spec.name] = name
        return value

    def autonomy_enabled(self, rule: str) -> bool:
        """Whether this component's declared autonomy rule ``rule`` (its ``AUTONOMY``
        table, ``fsw.core.commands.AutonomyRule``) is on now. Off unless the component
        says otherwise: a component with such a table overrides this."""
        return False

    def command_handlers(self) -> Iterator[tuple[int, str, CommandSpec, Any]]:
        """(opcode, name, spec, bound handler) of every declared command."""
        for spec in self.COMMANDS.values():
            yield self.gid(spec), f"{self.name}.{spec.name}", spec, getattr(self, spec.method)
