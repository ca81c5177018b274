"""Crawling to map: a latched module walks over the target on its gripper in MAPPING.

Cycle (``AUTO`` on, mode MAPPING, a gripper and the mapping app present): command a step
(``hal.gripper.Gripper.step``; the mapping app holds its frames meanwhile), wait while the
gripper reports ``stepping``, ask the mapping app for a depth frame at the new stance
(``Mapping.request_frame``: a fresh pose, the latched pose no longer standing for it), and
once that frame is fused plan the next step (``fsw.apps.crawl_planner``) from the pose
and the map. The first step turns by 0 and
walks 0: it seats the module in the stance the planner assumes. The goal and the cells
mapped go to the swarm (``Swarm.set_map_claim``), and the peers' claims and cells come
back from it, so the modules split the target without a master; a lost module's share
lapses and is taken over. Without a pose (a close view of a face shows the board no
corner to fix it on) the module turns in eighths to look round, and after ``LOOK_TURNS``
of them walks a step on. A module whose every cell is done or taken stops (event).
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from fsw.apps import quat
from fsw.apps.crawl_planner import CrawlPlanner, PlannerParams, cell_done_mask
from fsw.apps.surface_map import SurfaceMap
from fsw.core.component import Component
from fsw.core.events import EventSpec, Severity
from fsw.core.executive import FlightCore
from fsw.core.modes import Mode
from fsw.core.parameters import ParameterSpec
from fsw.core.telemetry import TelemetrySpec, TlmType
from hal.devices.vision import PoseReading
from hal.gripper import Gripper

_SEAT, _STEPPING, _LOOKING, _DONE = "seat", "stepping", "looking", "done"


class MapSource(Protocol):
    """What the crawl needs of the mapping app (``fsw.apps.mapping.Mapping``)."""

    map: SurfaceMap
    pose: PoseReading | None
    frames: int
    frame_failed: bool

    def hold_frames(self) -> None: ...

    def request_frame(self) -> None: ...

    def pose_stale(self) -> bool: ...


class Crawl(Component):
    """Crawl steps in MAPPING toward the frontier of the map (see module docstring)."""

    NAME = "crawl"
    ID = 0x2A
    DESCRIPTION = "crawl over the target in MAPPING: next-best view, split by claims"

    AUTO = ParameterSpec(1, True, description="crawl in MAPPING (else stay where latched)")
    STEP_M = ParameterSpec(2, 0.15, ge=0.0, le=0.25, units="m", description="step length")
    TILT_DEG = ParameterSpec(
        3, 20.0, ge=0.0, le=89.0, units="deg", description="stance: camera below the face"
    )
    DONE_FRACTION = ParameterSpec(4, 0.8, ge=0.05, le=1.0, description="cell done at")
    MAX_GOAL_STEPS = ParameterSpec(5, 25, ge=1, le=10_000, description="give a goal up after")
    LOOK_TURNS = ParameterSpec(
        6, 8, ge=1, le=64, description="eighth turns without a pose before walking on"
    )

    STEPS = TelemetrySpec(1, TlmType.U64, "", "crawl steps commanded")
    GOAL = TelemetrySpec(2, TlmType.U64, "", "map cell crawled to (255 none)")
    STATE = TelemetrySpec(3, TlmType.STR, "", "seat, stepping, looking or done")

    CRAWL_DONE = EventSpec(1, Severity.INFO, "crawl stopped after {steps} steps: {why}")
    STEP_REFUSED = EventSpec(2, Severity.WARNING, "crawl step refused: {why}")

    def __init__(
        self, core: FlightCore, gripper: Gripper | None, mapping: MapSource, swarm: Any
    ) -> None:
        super().__init__(core.services)
        self.core, self.gripper, self.mapping, self.swarm = core, gripper, mapping, swarm
        self.state = _SEAT
        self.steps = 0
        self._frames_seen = 0
        self._no_pose = 0
        self._refused = 0
        self.planner: CrawlPlanner | None = None

    def _planner(self) -> CrawlPlanner:
        if self.planner is None:
            p = self.param
            self.planner = CrawlPlanner(self.core.config.module_id, PlannerParams(
                done_fraction=p(self.DONE_FRACTION), step_m=p(self.STEP_M),
                tilt_rad=math.radians(p(self.TILT_DEG)), max_goal_steps=p(self.MAX_GOAL_STEPS),
            ))  # fmt: skip
        return self.planner

    def _command(self, turn_rad: float, length_m: float) -> None:
        assert self.gripper is not None
        self.mapping.hold_frames()
        result = self.gripper.step(turn_rad, length_m)
        if not result.ok:
            self._refused += 1
            if self._refused >= 3:
                self._stop(f"the gripper refused 3 steps in a row ({result.detail[:60]})")
                return
            self.emit(self.STEP_REFUSED, why=str(result.detail)[:80])
            self._frames_seen = self.mapping.frames
            self.mapping.request_frame()  # not moving after all: look from here
            self.state = _LOOKING
            return
        self._refused = 0
        self.steps += 1
        self.set_tlm(self.STEPS, self.steps)
        self.state = _STEPPING

    def _stop(self, why: str) -> None:
        self.state = _DONE
        self.emit(self.CRAWL_DONE, steps=self.steps, why=why)
        if self.swarm is not None:
            self.swarm.set_map_claim(None, self._done_mask())

    def team_coverage(self) -> float:
        """Fraction 0..1 of the map cells done by this module or a live peer (what the
        capture app ends MAPPING on: ``capture.MAP_DONE_COVERAGE``)."""
        mask = self._done_mask() | (self.swarm.peer_map_done() if self.swarm is not None else 0)
        return bin(mask).count("1") / len(self._planner().dirs)

    def _done_mask(self) -> int:
        return cell_done_mask(self.mapping.map.bins, self._planner().p)

    def _plan(self) -> None:
        """The next step from the fresh pose and the map (or stop)."""
        pose = self.mapping.pose
        if pose is None or not pose.valid or self.mapping.pose_stale():
            # look round in eighths (the 60° field then sweeps every direction) for a
            # view the board can fix a pose on; after a full turn, walk on and look again
            self._no_pose += 1
            if self._no_pose % self.param(self.LOOK_TURNS) == 0:
                self._command(0.0, self.param(self.STEP_M))
            else:
                self._command(math.pi / 4.0, 0.0)
            return
        self._no_pose = 0
        R_CT = quat.matrix(quat.normalize(np.asarray(pose.q_CT, dtype=float)))
        here_T = -R_CT.T @ np.asarray(pose.r_C_m, dtype=float)
        own = self._done_mask()
        peers = self.swarm.peer_map_done() if self.swarm is not None else 0
        claims = self.swarm.peer_map_claims() if self.swarm is not None else {}
        planner = self._planner()
        goal = planner.choose_goal(here_T, own | peers, claims)
        if self.swarm is not None:
            self.swarm.set_map_claim(goal, own)
        self.set_tlm(self.GOAL, 255 if goal is None else goal)
        if goal is None:
            self._stop("every cell of the map is done or taken")
            return
        step = planner.step_towards(goal, R_CT)
        self._command(step.turn_rad, step.length_m)

    def step(self) -> None:
        """Advance the cycle of the module docstring."""
        if self.gripper is None or not self.param(self.AUTO):
            return
        if self.core.modes.mode is not Mode.MAPPING or self.state == _DONE:
            return
        if self.state == _SEAT:
            self._command(0.0, 0.0)
        elif self.state == _STEPPING:
            t = self.gripper.read_telemetry()
            if t.valid and t.latched and not t.stepping:
                self._frames_seen = self.mapping.frames
                self.mapping.request_frame()
                self.state = _LOOKING
        elif self.state == _LOOKING and (
            self.mapping.frames > self._frames_seen or self.mapping.frame_failed
        ):
            self._plan()
        self.set_tlm(self.STATE, self.state)
