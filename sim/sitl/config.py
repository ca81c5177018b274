"""Run configuration of the SITL and its fault flags (validated at the edge).

Fault flags (``--fault``, repeatable), times in seconds of scene time:

- ``lose-module=ID@T``: module ID's computer stops at T (no more frames; its devices
  fall silent and its actuators to zero; the body stays in the plant);
- ``radio-outage=T0-T1``: no frame crosses any ground link (up or down) in [T0, T1);
- ``wheel-stuck=ID[:AXIS][@T]``: a wheel of module ID (axis 0 by default) seizes at T
  (default 0): no torque reaches it, its speed telemetry freezes;
- ``nozzle-stuck-open=ID[@T]``: all four nozzles of module ID open at T and stay open
  until the propellant is gone;
- ``nozzle-dead=ID``: the nozzle chip of module ID answers nothing;
- ``battery-cell=ID[@T]``: one of the two series cells of module ID shorts at T: half the
  voltage and half the stored energy;
- ``tether-break=ID@T``: module ID's tether parts at its attachment at T (its load pin
  reads 0 from then on);
- ``tether-slack=ID@T``: from T module ID's tether is no longer straight: its load pin
  sees 5 % of the load a taut tether would carry (the plant's dynamics keep the taut
  tether: the fault is in what reaches the pin);
- ``tether-snag=ID@T``: from T module ID's tether is caught: its load pin reads a held
  950 N (the plant's dynamics leave the snag load out);
- ``crosslink-impostor=T``: at T an attacker on the UHF channel transmits, in every
  module's name, a heartbeat it forged without the swarm key (``sim.sitl.attack``);
- ``crosslink-replay=T``: at T the attacker re-transmits every genuine heartbeat it has
  heard so far.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

MODULE_IDS = (1, 2, 3)
FAULT_KINDS = (
    "lose-module", "radio-outage", "wheel-stuck", "nozzle-stuck-open", "nozzle-dead",
    "battery-cell", "tether-break", "tether-slack", "tether-snag", "crosslink-impostor",
    "crosslink-replay",
)  # fmt: skip
#: faults of the whole channel: a time, no module
_CHANNEL_KINDS = ("crosslink-impostor", "crosslink-replay")

_NUM = r"([0-9]+(?:\.[0-9]*)?(?:[eE][-+]?[0-9]+)?)"


class Fault(BaseModel):
    """One injected fault (see the module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: Literal[
        "lose-module", "radio-outage", "wheel-stuck", "nozzle-stuck-open", "nozzle-dead",
        "battery-cell", "tether-break", "tether-slack", "tether-snag", "crosslink-impostor",
        "crosslink-replay",
    ]  # fmt: skip
    module: int | None = Field(default=None, ge=1, le=3)
    axis: int = Field(default=0, ge=0, le=2)
    t_s: float = Field(default=0.0, ge=0.0)
    until_s: float | None = None

    @model_validator(mode="after")
    def _consistent(self) -> Fault:
        if self.kind == "radio-outage":
            if self.until_s is None or not self.until_s > self.t_s:
                raise ValueError(f"radio-outage: end {self.until_s} must be after start {self.t_s}")
        elif self.module is None and self.kind not in _CHANNEL_KINDS:
            raise ValueError(f"{self.kind}: a module id (1, 2 or 3) is required")
        return self

    def label(self) -> str:
        if self.kind == "radio-outage":
            return f"radio-outage={self.t_s:g}-{self.until_s:g}"
        if self.kind in _CHANNEL_KINDS:
            return f"{self.kind}={self.t_s:g}"
        axis = f":{self.axis}" if self.kind == "wheel-stuck" else ""
        return f"{self.kind}={self.module}{axis}@{self.t_s:g}"


def parse_fault(text: str) -> Fault:
    """A ``Fault`` from its flag text; ``ValueError`` naming the flag and the expected form."""
    kind, sep, value = text.partition("=")
    forms = {
        "lose-module": "lose-module=ID@T",
        "radio-outage": "radio-outage=T0-T1",
        "wheel-stuck": "wheel-stuck=ID[:AXIS][@T]",
        "nozzle-stuck-open": "nozzle-stuck-open=ID[@T]",
        "nozzle-dead": "nozzle-dead=ID",
        "battery-cell": "battery-cell=ID[@T]",
        "tether-break": "tether-break=ID@T",
        "tether-slack": "tether-slack=ID@T",
        "tether-snag": "tether-snag=ID@T",
        "crosslink-impostor": "crosslink-impostor=T",
        "crosslink-replay": "crosslink-replay=T",
    }
    if kind not in forms or not sep:
        raise ValueError(
            f"--fault {text!r}: unknown fault; expected one of {', '.join(forms.values())}"
        )
    patterns = {
        "lose-module": rf"^([123])@{_NUM}$",
        "radio-outage": rf"^{_NUM}-{_NUM}$",
        "wheel-stuck": rf"^([123])(?::([012]))?(?:@{_NUM})?$",
        "nozzle-stuck-open": rf"^([123])(?:@{_NUM})?$",
        "nozzle-dead": r"^([123])$",
        "battery-cell": rf"^([123])(?:@{_NUM})?$",
        "tether-break": rf"^([123])@{_NUM}$",
        "tether-slack": rf"^([123])@{_NUM}$",
        "tether-snag": rf"^([123])@{_NUM}$",
        "crosslink-impostor": rf"^{_NUM}$",
        "crosslink-replay": rf"^{_NUM}$",
    }
    m = re.match(patterns[kind], value)
    if m is None:
        raise ValueError(
            f"--fault {text!r}: expected {forms[kind]} (module ID 1, 2 or 3; times in s)"
        )
    g = m.groups()
    fields: dict[str, object]
    if kind == "radio-outage":
        fields = {"t_s": float(g[0]), "until_s": float(g[1])}
    elif kind in _CHANNEL_KINDS:
        fields = {"t_s": float(g[0])}
    elif kind in ("lose-module", "tether-break", "tether-slack", "tether-snag"):
        fields = {"module": int(g[0]), "t_s": float(g[1])}
    elif kind == "wheel-stuck":
        fields = {"module": int(g[0]), "axis": int(g[1] or 0), "t_s": float(g[2] or 0.0)}
    elif kind == "nozzle-dead":
        fields = {"module": int(g[0])}
    else:
        fields = {"module": int(g[0]), "t_s": float(g[1] or 0.0)}
    return Fault.model_validate({"kind": kind, **fields})


class SitlConfig(BaseModel):
    """One SITL run.

    ``start``: ``deploy`` flies the scene from its initial conditions (the star in flight
    toward the target); ``latched`` starts with every module already latched on a face of
    the target (camera facing it) — the tether-free phases alone (mapping, disposal; the
    benchmark). ``coast_s``: seconds of flight toward the target before the scene's initial
    state (the phases STOWED … APPROACH happen in it). ``mapping_s`` sets the flight
    parameter ``capture.MAPPING_MAX_S``; ``disposal_s`` is how long disposal is watched
    once every live module is in DISPOSAL and inflated; ``max_s`` caps the whole run.
    ``flight_params``: further flight parameter values (``component.NAME`` → value).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    scene: str = "capture-spin"
    coast_s: float = Field(default=20.0, ge=0.0, le=3600.0)
    seed: int = Field(default=0, ge=0, le=2**32 - 1)
    start: Literal["deploy", "latched"] = "deploy"
    frame_hz: float = Field(default=50.0, gt=0.0, le=1000.0)
    capture_timeout_s: float = Field(default=10.0, gt=0.0)
    mapping_s: float = Field(default=600.0, gt=0.0)
    disposal_s: float = Field(default=600.0, gt=0.0)
    max_s: float = Field(default=3600.0, gt=0.0)
    record_hz: float = Field(default=1.0, gt=0.0, le=50.0)
    faults: tuple[Fault, ...] = ()
    procedure: Path | None = None
    flight: Literal["auto", "harness"] = "auto"
    plots: bool = True
    inflated_fraction: float = Field(default=0.5, gt=0.0, le=1.0)
    flight_params: dict[str, float | int | bool] = Field(default_factory=dict)
    progress_every_s: float = Field(
        default=10.0,
        gt=0.0,
        description="wall s between progress lines when stderr is not a terminal",
    )
    #: map coverage of the true surface the run must reach (None: the scene's own)
    required_coverage: float | None = Field(default=None, ge=0.0, le=1.0)
