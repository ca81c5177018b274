"""FlightCore: the core services of one module instance, wired together.

One :class:`FlightCore` per module (SITL builds three): a clock, the shared services
(event log, telemetry store, parameter store), the software bus, the scheduler, the
command dispatcher, the parameter service, the mode manager, health (liveness, limit
checker, watchdog kick) and the sequencer. Apps are components built on
``core.services`` and registered with :meth:`FlightCore.add_component`; their tasks go in
``core.scheduler``. See ``fsw/core/README.md``.
"""

from __future__ import annotations

import os
from typing import Any, TypeVar

from pydantic import BaseModel, ConfigDict, Field

from fsw.core.bus import Bus
from fsw.core.clock import Clock, SimulatedClock
from fsw.core.commands import CommandResponse
from fsw.core.component import Component, Services
from fsw.core.dictionary import Dictionary
from fsw.core.dispatcher import CommandDispatcher
from fsw.core.health import Health, LimitTables, SoftwareWatchdog
from fsw.core.modes import Mode, ModeManager
from fsw.core.parameter_service import ParameterService
from fsw.core.parameters import LoadResult
from fsw.core.scheduler import Scheduler, SchedulerConfig
from fsw.core.sequencer import Sequencer

C = TypeVar("C", bound=Component)

#: the core's own component classes, in id order (for the dictionary export)
CORE_COMPONENTS: tuple[type[Component], ...] = (
    Scheduler,
    CommandDispatcher,
    ParameterService,
    ModeManager,
    Health,
    Sequencer,
)


class CoreConfig(BaseModel):
    """Configuration of one module's core."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    module_id: int = Field(default=1, ge=1, le=255)
    scheduler: SchedulerConfig = SchedulerConfig()
    #: rate group of the health and sequencer tasks
    service_group: str = "medium"
    parameter_file: str | None = None
    initial_mode: Mode = Mode.STOWED
    event_capacity: int = Field(default=1024, ge=1)
    #: software watchdog timeout [s] (used when no hardware kick is given)
    watchdog_timeout_s: float = Field(default=3.0, gt=0, allow_inf_nan=False)
    limits: LimitTables = LimitTables()


class FlightCore:
    """Clock, bus, registries, scheduler, modes, health and sequencer of one module."""

    def __init__(
        self,
        config: CoreConfig | dict[str, Any] | None = None,
        clock: Clock | None = None,
        kick: Any = None,
    ) -> None:
        self.config = (
            config if isinstance(config, CoreConfig) else CoreConfig.model_validate(config or {})
        )
        cfg = self.config
        self.clock: Clock = SimulatedClock() if clock is None else clock
        self.services = Services.create(self.clock, cfg.event_capacity)
        self.events = self.services.events
        self.telemetry = self.services.telemetry
        self.parameters = self.services.parameters
        self.bus = Bus()
        self.scheduler = Scheduler(cfg.scheduler, services=self.services)
        self.dispatcher = CommandDispatcher(self.services)
        self.params = ParameterService(self.services, cfg.parameter_file)
        self.modes = ModeManager(self.services, cfg.initial_mode)
        self.watchdog: SoftwareWatchdog | None = None
        if kick is None:
            self.watchdog = SoftwareWatchdog(self.clock, round(cfg.watchdog_timeout_s * 1e9))
            kick = self.watchdog.kick
        self.health = Health(self.services, self.scheduler, self.dispatcher, kick)
        self.sequencer = Sequencer(self.services, self.dispatcher)
        self.components: list[Component] = [self.dispatcher]
        for comp in (self.scheduler, self.params, self.modes, self.health, self.sequencer):
            self.add_component(comp)
        group = cfg.service_group
        self.scheduler.add_task("sequencer", self.sequencer.step, group, priority=900)
        self.scheduler.add_task("health", self.health.step, group, priority=1000)

    def add_component(self, component: C) -> C:
        """Register an app (built on ``core.services``): its commands become dispatchable."""
        if component.services is not self.services:
            raise ValueError(f"component {component.name}: build it on this core's services")
        Dictionary([*self.components, component])  # unique names and ids, or ValueError
        if component is not self.dispatcher:
            self.dispatcher.register(component)
        self.components.append(component)
        return component

    def dictionary(self) -> dict[str, Any]:
        """The dictionary of every registered component."""
        return Dictionary(self.components).export()

    def start(self) -> LoadResult:
        """Boot: load parameters (defaults on any problem), limit tables, frame epoch."""
        result = self.params.load()
        self.health.load_tables(self.config.limits)
        self.scheduler.start()
        return result

    def command(
        self, command: int | str, args: Any = None, authority: str | None = None
    ) -> CommandResponse:
        """Dispatch one command (ground, sequencer and FDIR all come through here);
        ``authority`` for critical ones (``CommandDispatcher.dispatch``)."""
        return self.dispatcher.dispatch(command, args, authority)

    def run_frame(self) -> int:
        return self.scheduler.run_frame()

    def run(self, until_ns: int | None = None, frames: int | None = None) -> int:
        return self.scheduler.run(until_ns=until_ns, frames=frames)

    @staticmethod
    def parameter_path(folder: str | os.PathLike[str], module_id: int) -> str:
        """Conventional parameter file of a module: ``<folder>/module<N>.params``."""
        return os.path.join(folder, f"module{module_id}.params")
