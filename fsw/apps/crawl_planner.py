"""Where a latched module crawls next: next-best view over the frontier of its map.

No shape is assumed. The planner works on the map's equal-solid-angle direction bins
around the target's centre (``fsw.apps.surface_map``), grouped into coarse *cells*
(``cell_bands`` × ``cell_sectors``; each cell a block of bins). A cell is *done* when at
least ``done_fraction`` of its bins hold a mapped point — in this module's map, or as a
live peer reports it over the crosslink. The frontier is every cell not done.

Choice of goal (leaderless, from received messages only): the nearest frontier cell (angle
between the direction of the module's camera from the target centre and the cell's
centre direction) that no live peer claims; a cell both claim stays with the lower module
id, so two modules never chase one cell for long; a lost peer's claims and done cells
lapse with it (what it mapped never reaches the ground). A goal chased for
``max_goal_steps`` steps without becoming done is given up (this module only).

Step toward the goal: the module knows its camera's place ``c_T`` and axes in ``T`` from
the vision pose, and, from the stance geometry (``tilt_rad``: the camera looks that far
below the face it stands on), the face normal ``n = cos τ y_C − sin τ z_C`` and heading
``h = sin τ y_C + cos τ z_C``. The goal direction projected on the face plane gives the
turn (signed about ``n``) and the step goes ``step_m`` along it; where the projection
vanishes, a goal straight behind the target is walked to straight ahead, and one straight
above the face (under the module, which its camera cannot see) by a quarter turn and half
a step, spiralling out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PlannerParams:
    """Cells (``cell_bands`` × ``cell_sectors`` must divide the map's bins), the done
    threshold, the step length (m), the stance tilt (rad), the give-up count."""

    cell_bands: int = 4
    cell_sectors: int = 12
    done_fraction: float = 0.8
    step_m: float = 0.15
    tilt_rad: float = math.radians(20.0)
    max_goal_steps: int = 25


@dataclass(frozen=True)
class Step:
    """A crawl step: turn about the face normal (rad, right-handed), then walk (m)."""

    turn_rad: float
    length_m: float


def cell_done_mask(bins: np.ndarray, p: PlannerParams) -> int:
    """Bit ``c`` set when cell ``c`` (band-major) of the bins (bands, sectors) is done."""
    B, S = bins.shape
    if B % p.cell_bands or S % p.cell_sectors:
        raise ValueError(f"bins {B}x{S} are not a multiple of the cells "
                         f"{p.cell_bands}x{p.cell_sectors}")  # fmt: skip
    blocks = bins.reshape(p.cell_bands, B // p.cell_bands, p.cell_sectors, S // p.cell_sectors)
    frac = blocks.mean(axis=(1, 3)).ravel()
    return sum(1 << c for c in np.flatnonzero(frac >= p.done_fraction).tolist())


def cell_directions(p: PlannerParams) -> np.ndarray:
    """Unit centre direction (C, 3) of each cell (equal cos θ bands, equal azimuths)."""
    cz = -1.0 + (np.arange(p.cell_bands) + 0.5) * 2.0 / p.cell_bands
    az = -math.pi + (np.arange(p.cell_sectors) + 0.5) * 2.0 * math.pi / p.cell_sectors
    z, a = np.meshgrid(cz, az, indexing="ij")
    r = np.sqrt(1.0 - z**2)
    return np.column_stack([(r * np.cos(a)).ravel(), (r * np.sin(a)).ravel(), z.ravel()])


class CrawlPlanner:
    """Goal and step choice of one module (see the module docstring)."""

    def __init__(self, module: int, params: PlannerParams | None = None) -> None:
        self.module = module
        self.p = params or PlannerParams()
        self.dirs = cell_directions(self.p)
        self.goal: int | None = None
        self.given_up: set[int] = set()
        self._goal_steps = 0

    def choose_goal(self, here_T: np.ndarray, done_mask: int, claims: dict[int, int]) -> int | None:
        """The goal cell from ``here_T`` (camera in ``T``, m), the done cells (own | live
        peers') and the live peers' claims {module: cell}; None when nothing is left."""
        u = here_T / max(float(np.linalg.norm(here_T)), 1e-9)
        taken = {c for m, c in claims.items() if m < self.module or c != self.goal}
        if self.goal is not None and (done_mask >> self.goal) & 1:
            self.goal = None
        if self.goal is not None and self.goal in taken:
            self.goal = None
        if self.goal is not None and self._goal_steps >= self.p.max_goal_steps:
            self.given_up.add(self.goal)
            self.goal = None
        if self.goal is None:
            free = [c for c in range(len(self.dirs)) if not (done_mask >> c) & 1
                    and c not in taken and c not in self.given_up]  # fmt: skip
            if not free:
                return None
            self.goal = max(free, key=lambda c: float(self.dirs[c] @ u))
            self._goal_steps = 0
        return self.goal

    def step_towards(self, goal: int, R_CT: np.ndarray) -> Step:
        """The step toward cell ``goal`` for a camera with attitude ``R_CT`` (3, 3: ``T``
        vectors into ``C``) standing as the module docstring says."""
        self._goal_steps += 1
        tau = self.p.tilt_rad
        ey, ez = R_CT.T[:, 1], R_CT.T[:, 2]  # the camera's y and z axes in T
        n = math.cos(tau) * ey - math.sin(tau) * ez
        h = math.sin(tau) * ey + math.cos(tau) * ez
        g = self.dirs[goal]
        t = g - (g @ n) * n
        if float(np.linalg.norm(t)) < 0.05:
            # straight behind the target: any way is the shortest; straight above the
            # face: spiral out, looking round
            if g @ n < 0.0:
                return Step(0.0, self.p.step_m)
            return Step(math.pi / 2.0, 0.5 * self.p.step_m)
        turn = math.atan2(float(np.cross(h, t) @ n), float(h @ t))
        return Step(turn, self.p.step_m)
