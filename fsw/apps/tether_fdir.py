"""Tether faults from the load pin: over-tension, slack, break.

The load pin (``hal.tether``) reports the peak tension at the module's attachment since
its last sample. What a healthy tether shows depends on the phase:

* **Over-tension** (any phase the pin is read): ``over_samples`` samples in a row at or
  above ``over_n`` — a held load near the tether's strength *(assumed: 900 N, 38 % of the
  reference tether's 2.36 kN break load, E A ε_break = 25 GPa · π (0.5 mm)² · 0.12)*, for
  at least one sample period (0.1 s). The capture's contact spike is one sample: in the
  reference mission the pins read 360–380 N, ~360 N, then their 1 kN full scale for one
  sample, then 590–670 N and falling; a single full-scale sample is not over-tension.
* **While the tether should be taut** (APPROACH, once SEPARATION found it taut, until the
  star first meets the target: then the arms wrap and slacken by design), every
  tensioning pulse of the propulsion app (``propulsion.FIRINGS`` grew since the last
  sample) reaches the pin in the next sample: a taut tether transmits the thrust along
  its arm (0.5 N at the study's thrust). After a pulse,

  - a sample below ``floor_n`` (nothing transmitted) is a **break**: one pulse suffices,
    so a break is seen at the first pulse after it plus one sample — at most
    ``TENSION_MIN_INTERVAL_S`` + one sequencer step (0.5 s + 0.1 s) after the break;
  - a sample between ``floor_n`` and ``taut_n`` (the tether takes part of the pulse: it is
    no longer straight) counts towards **slack**, declared after ``slack_pulses`` such
    pulses in a row (one answered taut resets the count).

  Limit: a slack tether that transmits nothing at all reads exactly as a broken one on
  the pin alone; it is reported as a break (the safer reading). Between pulses a taut,
  unspun star carries no load, so a sample without a pulse before it says nothing.

A healthy run never alarms: the pulses of the nominal mission are all answered at the
full 0.5 N (tested in the SITL); the floor is 2 % of that.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass


class TetherState(enum.IntEnum):
    """What the monitor concludes (the value is telemetry)."""

    OK = 0
    SLACK = 1
    OVER_TENSION = 2
    BROKEN = 3


@dataclass(frozen=True)
class TetherFdirParams:
    """``over_n`` over-tension limit held ``over_samples`` samples, ``floor_n`` nothing
    transmitted, ``taut_n`` a taut answer, ``slack_pulses`` partial answers in a row for
    slack (see the docstring)."""

    over_n: float = 900.0
    floor_n: float = 0.01
    taut_n: float = 0.05
    slack_pulses: int = 3
    over_samples: int = 2


class TetherMonitor:
    """Feed it every load-pin sample; it returns the first fault it sees (then latches)."""

    def __init__(self, params: TetherFdirParams | None = None) -> None:
        self.p = params or TetherFdirParams()
        self.state = TetherState.OK
        self.reason = ""
        self._partial = 0
        self._over = 0

    def sample(self, tension_n: float, pulsed: bool, expect_taut: bool) -> TetherState:
        """One sample: ``tension_n`` (peak since the last), ``pulsed`` (a tensioning pulse
        fired since the last sample), ``expect_taut`` (the phase keeps the tether taut).
        Returns the state (a fault is kept once found)."""
        if self.state is not TetherState.OK:
            return self.state
        p = self.p
        if math.isnan(tension_n):  # no information
            return self.state
        self._over = self._over + 1 if tension_n >= p.over_n else 0
        if self._over >= p.over_samples:
            why = (
                f"tether over-tension: {self._over} samples >= {p.over_n:g} N "
                f"(last {tension_n:.1f} N)"
            )
            return self._fault(TetherState.OVER_TENSION, why)
        if not (expect_taut and pulsed):
            return self.state
        if tension_n < p.floor_n:
            return self._fault(
                TetherState.BROKEN,
                f"tether break: a tensioning pulse gave {tension_n:.3f} N at the load pin "
                f"(< {p.floor_n:g} N)",
            )
        if tension_n < p.taut_n:
            self._partial += 1
            if self._partial >= p.slack_pulses:
                return self._fault(
                    TetherState.SLACK,
                    f"tether slack: {self._partial} pulses in a row answered below "
                    f"{p.taut_n:g} N (last {tension_n:.3f} N)",
                )
        else:
            self._partial = 0
        return self.state

    def _fault(self, state: TetherState, reason: str) -> TetherState:
        self.state, self.reason = state, reason
        return state
