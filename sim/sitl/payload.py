"""Emulators of the two payload devices the flight apps added (``drivers/can/payload.dbc``):
the micro-spine gripper and the tether load pin, on the module's in-memory CAN bus.

They live here, not in ``sim.devices``, because only the SITL plant knows contact and
tension. The device registry (``drivers.registry``: ``gripper``, ``tether``, optional)
names them; ``sim.devices.rig.InMemoryRig(view, optional=("gripper", "tether"))`` puts
them on the module's CAN bus with ``sim.devices.endpoints.CanEndpoint`` and the payload
DBC codec, so the wire is the same definition the drivers use.

Gripper *(assumed behaviour)*: ``Contact`` while any corner of the module touches the
target (the plant's contact state) or once latched; ENGAGE arms the spines, and the module
latches at the first instant it is engaged and in contact (then ``Latched``,
``EngagedFraction`` 1); RELEASE retracts (a latched module stays latched in the plant:
the rigid assembly cannot let go — logged by the plant if it ever happens). STEP (action 3)
starts a crawl step in the plant (``sim.sitl.crawl``: the pads turn and move in turn over
``step_s``, keeping hold): meanwhile ``Stepping`` with ``Latched`` and half the spines
engaged, and the motor draws 0.3 A; a step
the plant cannot take (not latched on the assembly, already stepping) answers ``Fault``.
Load pin *(assumed conditioner)*: peak-hold — each sample reports the largest tension of
the arm's last segment at the module's attachment since the previous sample, N (0 once
latched: no load), clipped to the DBC range, and restarts the peak; deployed length = the
arm length. A plain sample-and-hold read at the sequencer's 10 Hz would miss both loads
the mission needs to see: a 2 ms tensioning pulse (the tether carries the thrust only
while the nozzles fire) and the contact spike (hundreds of N for a few milliseconds).
"""

from __future__ import annotations

import math
from typing import Any

from sim.devices.base import Emulator
from sim.sitl.plant import ModuleView

TENSION_MAX_N = 1000.0


class GripperEmulator(Emulator):
    """GRIPPER_CMD → GRIPPER_TLM for module ``view.k``."""

    REQUESTS = ("GRIPPER_CMD",)

    def __init__(self, view: ModuleView, node: int = 0) -> None:
        super().__init__(view)
        self.view = view
        self.node = node
        self.engaged = False

    def step(self, t_s: float, dt_s: float) -> None:
        """Latch when engaged and touching (the plant records it)."""
        if self.engaged:
            self.view.plant.try_latch(self.view.k)

    def handle(self, name: str, s: dict[str, float]) -> list[tuple[str, dict[str, Any]]]:
        """Engage / release / query, then telemetry."""
        action = int(s["Action"])
        if action == 1:
            self.engaged = True
            self.view.plant.engaged.add(self.view.k)
            self.view.plant.try_latch(self.view.k)
        elif action == 2:
            self.engaged = False
            self.view.plant.engaged.discard(self.view.k)
        refused = False
        if action == 3:
            refused = not self.view.crawl_step(math.radians(s["Turn"]), float(s["StepLength"]))
        plant, k = self.view.plant, self.view.k
        stepping = self.view.crawling()
        latched = plant.latched_at[k] is not None
        return [("GRIPPER_TLM", {
            "Contact": int(latched or plant.in_contact(k)), "Latched": int(latched),
            "Fault": int(refused), "Stepping": int(stepping),
            "EngagedFraction": (0.5 if stepping else 1.0) if latched
            else (0.2 if self.engaged else 0.0),
            "MotorCurrent": 0.3 if stepping else (0.05 if self.engaged and not latched else 0.0),
        })]  # fmt: skip


class TetherEmulator(Emulator):
    """TETHER_REQ → TETHER_TLM for module ``view.k``."""

    REQUESTS = ("TETHER_REQ",)

    def __init__(self, view: ModuleView, node: int = 0) -> None:
        super().__init__(view)
        self.view = view
        self.node = node

    def handle(self, name: str, s: dict[str, float]) -> list[tuple[str, dict[str, Any]]]:
        """One tension sample."""
        plant, k = self.view.plant, self.view.k
        tension = min(plant.take_peak_tension_n(k), TENSION_MAX_N)
        return [("TETHER_TLM", {
            "Tension": tension, "DeployedLength": plant.arm_length_m, "Fault": 0,
        })]  # fmt: skip
