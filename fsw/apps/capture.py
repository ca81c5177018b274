"""Capture sequencer: the mission phases of SPEC.md §1 from sensor data.

Drives ``core.modes`` (the only place the mode changes); every condition is a parameter.

==============  ===========================================================  =========
transition      condition                                                    swarm
==============  ===========================================================  =========
STOWED→DEPLOYED ``STOWED_DWELL_S`` after boot (the deployer's release; there  no
                is no release switch among the devices) or ``DEPLOY``
DEPLOYED→SEP.   body rate below ``adcs.DETUMBLED_RADPS`` (ADCS ``DETUMBLED``)  agreed
                for ``DETUMBLE_HOLD_S``
SEP.→APPROACH   tether taut: the tensioning pulses reach the load pin —         agreed
                ``TAUT_RESPONSES`` samples ≥ ``TAUT_TENSION_N`` within the last
                ``TAUT_WINDOW_S`` (without a tension sensor: ``SEPARATION_MAX_S``)
APPROACH→CAPT.  target range (vision) ≤ ``CAPTURE_RANGE_M``, or contact: a     no
                tension jump ≥ ``CONTACT_TENSION_N`` or the gripper's contact
                switch
CAPTURE→LATCHED wrap: the gripper's contact switch closed, or a contact spike    no
                (≥ ``CONTACT_TENSION_N``, in CAPTURE or the one that began it)
                with the target within ``WRAP_RANGE_M`` (vision; a module with
                no load pin: that range alone) → gripper ENGAGE; latched when
                the gripper reports it. No latch in ``CAPTURE_TIMEOUT_S``: back
                to APPROACH (retry; the mode table allows it)
LATCHED→MAPPING ``LATCHED_DWELL_S`` in LATCHED                                   agreed
MAPPING→DISP.   map coverage ≥ ``MAP_DONE_COVERAGE`` or ``MAPPING_MAX_S``         agreed
==============  ===========================================================  =========

Why these criteria, with the numbers of SPEC.md §2 (0.5 N from all four nozzles, Isp
0.6 s so ``g0 Isp`` = 5.88 m/s, 60 g of propellant: 0.5 N for 0.71 s in all). An unspun
star carries tension only while a module thrusts, so a tension *held* for 1 s would
cost 0.5 N · 1 s / 5.88 m/s = 85 g of propellant (more than there is); even a duty cycle
whose mean is 0.05 N for 1 s costs 8.5 g (14 %), and the pin still sees pulses. What
shows a taut tether is that each tensioning pulse of the propulsion app is transmitted
to the load pin (a slack tether transmits nothing): three 2 ms pulses (0.5 s apart)
cost 3 × 0.17 g = 0.51 g (0.85 %). At contact the module hits the target and rests
against it, so its last segment goes slack: the load pin shows a spike (hundreds of N
for milliseconds) and then ~0 — there is no held wrap tension to wait for; contact is
the spike, the gripper's contact switch and the vision range.

"agreed": the swarm app's leaderless agreement (``fsw.apps.swarm``). Tension comes from
the tether load pin (``hal.tether``), published on ``tether.tension`` for propulsion;
range from the vision app's ``vision.pose``. The tether is read every step in
SEPARATION, APPROACH and CAPTURE (the load pin reports the peak since its last sample),
the gripper in APPROACH and CAPTURE (and each ``LATCH_CHECK_S`` in LATCHED and after, to
notice a lost latch: SAFE; the gripper's ``stepping`` flag during a crawl step is no
lost latch either).

Gripper release (``RELEASE_GRIPPER``) is irreversible once latched — the module lets go
of the target and nothing on board can fly it back — so it is critical: it runs only with
the operator's two-step arm at the link. Nothing on board releases: the sequencer never
does, and a crawl step (``fsw.apps.crawl``) moves the spine pads in turn, keeping hold.

Tether FDIR (``fsw.apps.tether_fdir``): every load-pin sample goes to the tether monitor —
over-tension (``OVER_SAMPLES`` samples in a row at or above ``OVER_TENSION_N``) in any
phase (the pin is also read each ``LATCH_CHECK_S`` once latched); in APPROACH, where the
tether is kept taut until the first contact spike, a tensioning pulse
(``propulsion.FIRINGS`` grew) answered below ``BREAK_FLOOR_N`` is a break, and
``SLACK_PULSES`` answered below ``TAUT_TENSION_N`` in a row are slack. Each fault puts
the module in SAFE with its reason (``TETHER_FAULT``, telemetry ``TETHER_STATE``).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from fsw.apps.tether_fdir import TetherFdirParams, TetherMonitor, TetherState
from fsw.apps.topics import POSE_TOPIC, TENSION_TOPIC
from fsw.core.commands import CommandError, NoArgs, command
from fsw.core.component import Component
from fsw.core.events import EventSpec, Severity
from fsw.core.executive import FlightCore
from fsw.core.modes import Mode
from fsw.core.parameters import ParameterSpec
from fsw.core.telemetry import TelemetrySpec, TlmType
from hal.devices.vision import PoseReading
from hal.gripper import Gripper
from hal.tether import TetherSensor


class Agreement(Protocol):
    """The swarm's mode agreement as the sequencer uses it (``fsw.apps.swarm.Swarm``)."""

    def propose(self, target: Mode | None) -> None: ...

    def agreed(self, target: Mode) -> bool: ...


_TETHER_MODES = (Mode.SEPARATION, Mode.APPROACH, Mode.CAPTURE)
_LATCHED_MODES = (Mode.LATCHED, Mode.MAPPING, Mode.DISPOSAL)


class CaptureSequencer(Component):
    """Phase logic of one module (see module docstring)."""

    NAME = "capture"
    ID = 0x25
    DESCRIPTION = "mission phases from sensor data, swarm-agreed transitions"
    AUTO = ParameterSpec(1, True, description="advance phases automatically")
    STOWED_DWELL_S = ParameterSpec(2, 1.0, ge=0.0, le=1e6, units="s")
    DETUMBLE_HOLD_S = ParameterSpec(3, 2.0, ge=0.0, le=3600.0, units="s")
    TAUT_TENSION_N = ParameterSpec(4, 0.05, ge=0.0, le=100.0, units="N")
    SEPARATION_MAX_S = ParameterSpec(6, 30.0, ge=0.0, le=1e5, units="s")
    CAPTURE_RANGE_M = ParameterSpec(7, 2.5, ge=0.0, le=1000.0, units="m")
    CONTACT_TENSION_N = ParameterSpec(8, 2.0, ge=0.0, le=1000.0, units="N")
    WRAP_RANGE_M = ParameterSpec(11, 1.0, ge=0.0, le=100.0, units="m")
    CAPTURE_TIMEOUT_S = ParameterSpec(12, 60.0, ge=0.0, le=1e5, units="s")
    LATCHED_DWELL_S = ParameterSpec(13, 5.0, ge=0.0, le=1e5, units="s")
    MAP_DONE_COVERAGE = ParameterSpec(
        14, 0.98, ge=0.0, le=1.0, description="the team's map cells done (crawl) to end MAPPING"
    )
    MAPPING_MAX_S = ParameterSpec(15, 300.0, ge=0.0, le=1e7, units="s")
    LATCH_CHECK_S = ParameterSpec(16, 5.0, ge=0.0, le=3600.0, units="s")
    LATCH_WITHOUT_GRIPPER = ParameterSpec(
        17, False, description="no gripper device: take wrap as latch (SITL before its emulator)"
    )
    TAUT_RESPONSES = ParameterSpec(
        18, 3, ge=1, le=1000, description="load-pin samples >= TAUT_TENSION_N that show taut"
    )
    TAUT_WINDOW_S = ParameterSpec(
        19, 2.0, ge=0.0, le=600.0, units="s", description="window of the TAUT_RESPONSES"
    )
    OVER_TENSION_N = ParameterSpec(
        20, 900.0, ge=0.0, le=1000.0, units="N", description="tether held-load limit (assumed)"
    )
    BREAK_FLOOR_N = ParameterSpec(
        21, 0.01, ge=0.0, le=10.0, units="N", description="a pulse answered below: break"
    )
    SLACK_PULSES = ParameterSpec(
        22, 3, ge=1, le=1000, description="pulses answered below TAUT_TENSION_N: slack"
    )
    OVER_SAMPLES = ParameterSpec(
        23, 2, ge=1, le=1000, description="samples in a row >= OVER_TENSION_N: over-tension"
    )

    PHASE_TIME = TelemetrySpec(1, TlmType.F64, "s", "time in the current phase")
    TENSION = TelemetrySpec(2, TlmType.F64, "N", "tether tension (load pin)")
    TAUT = TelemetrySpec(3, TlmType.BOOL, "", "tether taut")
    WRAPPED = TelemetrySpec(4, TlmType.BOOL, "", "wrap detected")
    LATCHED_FLAG = TelemetrySpec(5, TlmType.BOOL, "", "gripper latched")
    CONTACT = TelemetrySpec(6, TlmType.BOOL, "", "contact detected")
    TETHER_STATE = TelemetrySpec(
        7, TlmType.STR, "", "tether monitor: OK, SLACK, OVER_TENSION, BROKEN"
    )

    PHASE_DONE = EventSpec(1, Severity.INFO, "{phase} complete: {why}")
    CONTACT_EVT = EventSpec(2, Severity.INFO, "contact: {why}")
    WRAP_EVT = EventSpec(3, Severity.INFO, "wrap detected: {why}; engaging gripper")
    CAPTURE_ABORT = EventSpec(4, Severity.WARNING, "no latch after {t:.0f} s: back to APPROACH")
    LATCH_LOST = EventSpec(5, Severity.ERROR, "gripper latch lost: SAFE")
    GRIPPER_FAILED = EventSpec(6, Severity.WARNING, "gripper command failed: {reason}")
    TETHER_FAULT = EventSpec(7, Severity.ERROR, "{reason}: SAFE")
    GRIPPER_RELEASED = EventSpec(8, Severity.WARNING, "gripper released (was latched: {latched})")

    def __init__(
        self,
        core: FlightCore,
        swarm: Agreement,
        tether: TetherSensor | None = None,
        gripper: Gripper | None = None,
        coverage: object = None,
    ) -> None:
        super().__init__(core.services)
        self.core = core
        self.swarm = swarm
        self.tether = tether
        self.gripper = gripper
        #: callable giving the map coverage 0..1 (the crawl's ``team_coverage``: the
        #: fraction of map cells this module or a live peer has done)
        self.coverage = coverage
        self.tension_n = math.nan
        self.range_m = math.nan
        self.entered_s = 0.0
        self._mode: Mode | None = None
        self._since: dict[str, float] = {}
        self._prev_tension = math.nan
        self._responses: list[float] = []  # times of load-pin samples >= TAUT_TENSION_N
        self._spike_s = -math.inf  # last contact spike (>= CONTACT_TENSION_N)
        self.gripper_contact = False
        self.contact = self.wrapped = self.latched = False
        self._engaged = False
        self._last_latch_check = -math.inf
        self._tension_topic = core.bus.topic(TENSION_TOPIC, float)
        self._poses = core.bus.subscribe(core.bus.topic(POSE_TOPIC, PoseReading), depth=1)
        self._deploy = False
        self.tether_monitor: TetherMonitor | None = None
        self._firings = 0
        self._last_pin_check = -math.inf

    @command(1, NoArgs)
    def deploy(self, args: NoArgs) -> str:
        """The deployer has released the module (STOWED → DEPLOYED at the next step)."""
        self._deploy = True
        return "deploy noted"

    @command(2, NoArgs, critical=True, irreversible=True)
    def release_gripper(self, args: NoArgs) -> str:
        """Retract the gripper's spines: a latched module lets go of the target."""
        if self.gripper is None:
            raise CommandError("no gripper on this module")
        result = self.gripper.release()
        if not result.ok:
            self.emit(self.GRIPPER_FAILED, reason=result.fault.value)
            raise CommandError(f"gripper release: {result.fault.value} {result.detail}".strip())
        was = self.latched
        self.latched = self._engaged = False  # a commanded release is no lost latch
        self.set_tlm(self.LATCHED_FLAG, False)
        self.emit(self.GRIPPER_RELEASED, latched=was)
        return "gripper released"

    def _held(self, key: str, cond: bool, now: float, hold_s: float) -> bool:
        """``cond`` has been true continuously for ``hold_s``."""
        if not cond:
            self._since.pop(key, None)
            return False
        start = self._since.setdefault(key, now)
        return now - start >= hold_s

    def _go(self, target: Mode, why: str) -> None:
        phase = self.core.modes.mode.value
        if self.core.modes.request(target, f"capture: {why}"):
            self.emit(self.PHASE_DONE, phase=phase, why=why)

    def _sense(self, mode: Mode, now: float) -> None:
        pose = self._poses.pop()
        if pose is not None and pose.valid:
            self.range_m = float(np.linalg.norm(pose.r_C_m))
        if self.tether is not None and mode in _TETHER_MODES:
            r = self.tether.read()
            if r.valid:
                self._prev_tension, self.tension_n = self.tension_n, r.tension_n
                self.set_tlm(self.TENSION, r.tension_n)
                self.core.bus.publish(self._tension_topic, float(r.tension_n))
                if r.tension_n >= self.param(self.CONTACT_TENSION_N):
                    self._spike_s = now
                # taut until the star meets the target: after the contact the arms wrap
                # and slacken by design (a module still in APPROACH then, e.g. one that
                # waited for a lost peer, would read its pulses as a break)
                met = self._spike_s > -math.inf
                self._watch_tether(r.tension_n, mode is Mode.APPROACH and not met)
        elif (
            self.tether is not None
            and mode in _LATCHED_MODES
            and now - self._last_pin_check >= self.param(self.LATCH_CHECK_S)
        ):
            self._last_pin_check = now
            r = self.tether.read()
            if r.valid:
                self.set_tlm(self.TENSION, r.tension_n)
                self._watch_tether(r.tension_n, False)
        if self.gripper is not None and mode in (Mode.APPROACH, Mode.CAPTURE):
            g = self.gripper.read_telemetry()
            if g.valid:
                self.gripper_contact = bool(g.contact)

    def _watch_tether(self, tension_n: float, expect_taut: bool) -> None:
        """One load-pin sample to the tether monitor; a fault: SAFE with its reason."""
        if self.tether_monitor is None:
            p = self.param
            self.tether_monitor = TetherMonitor(TetherFdirParams(
                over_n=p(self.OVER_TENSION_N), floor_n=p(self.BREAK_FLOOR_N),
                taut_n=p(self.TAUT_TENSION_N), slack_pulses=p(self.SLACK_PULSES),
                over_samples=p(self.OVER_SAMPLES),
            ))  # fmt: skip
        try:
            firings = int(self.core.telemetry.channel("propulsion.FIRINGS").value or 0)
        except ValueError:  # no propulsion app: no pulses to judge by
            firings = self._firings
        pulsed, self._firings = firings > self._firings, firings
        mon = self.tether_monitor
        if mon.state is not TetherState.OK:
            return
        state = mon.sample(tension_n, pulsed, expect_taut)
        self.set_tlm(self.TETHER_STATE, state.name)
        if state is not TetherState.OK:
            self.emit(self.TETHER_FAULT, reason=mon.reason)
            self.core.modes.request(Mode.SAFE, f"capture: {mon.reason}")

    def step(self) -> None:
        """Sense, then check the exit condition of the current phase."""
        now = self.clock.now_ns() * 1e-9
        mode = self.core.modes.mode
        if mode is not self._mode:
            self._mode, self.entered_s = mode, now
            self._since.clear()
            self._responses.clear()
            self.swarm.propose(None)
        self._sense(mode, now)
        self.set_tlm(self.PHASE_TIME, now - self.entered_s)
        if mode in _LATCHED_MODES:
            self._check_latch(now)
        if not self.param(self.AUTO) or mode is Mode.SAFE:
            return
        dwell = now - self.entered_s
        p = self.param
        if mode is Mode.STOWED:
            if self._deploy or dwell >= p(self.STOWED_DWELL_S):
                self._go(Mode.DEPLOYED, "released from the deployer")
        elif mode is Mode.DEPLOYED:
            try:
                detumbled = bool(self.core.telemetry.channel("adcs.DETUMBLED").value)
            except ValueError:  # no ADCS on this module: nothing to wait for
                detumbled = True
            if self._held("rate", detumbled, now, p(self.DETUMBLE_HOLD_S)):
                self._swarm_go(Mode.SEPARATION, "detumbled")
        elif mode is Mode.SEPARATION:
            self._separation(now, dwell)
        elif mode is Mode.APPROACH:
            self._approach()
        elif mode is Mode.CAPTURE:
            self._capture(now, dwell)
        elif mode is Mode.LATCHED:
            if dwell >= p(self.LATCHED_DWELL_S):
                self._swarm_go(Mode.MAPPING, "latched dwell over")
        elif mode is Mode.MAPPING:
            cov = float(self.coverage()) if callable(self.coverage) else 0.0
            if cov >= p(self.MAP_DONE_COVERAGE):
                self._swarm_go(Mode.DISPOSAL, f"map coverage {cov:.3f}")
            elif dwell >= p(self.MAPPING_MAX_S):
                self._swarm_go(Mode.DISPOSAL, f"mapping time over (coverage {cov:.3f})")

    def _swarm_go(self, target: Mode, why: str) -> None:
        self.swarm.propose(target)
        if self.swarm.agreed(target):
            self._go(target, f"{why}; swarm agreed")

    def _separation(self, now: float, dwell: float) -> None:
        if self.tether is None:
            if dwell >= self.param(self.SEPARATION_MAX_S):
                self._swarm_go(Mode.APPROACH, "separation time over (no tension sensor)")
            return
        p = self.param
        taut = math.isfinite(self.tension_n) and self.tension_n >= p(self.TAUT_TENSION_N)
        if taut:
            self._responses.append(now)
        self._responses = [t for t in self._responses if now - t <= p(self.TAUT_WINDOW_S)]
        self.set_tlm(self.TAUT, taut)
        n = len(self._responses)
        if n >= p(self.TAUT_RESPONSES):
            self._swarm_go(
                Mode.APPROACH,
                f"tether taut: {n} load-pin samples >= {p(self.TAUT_TENSION_N):.3f} N "
                f"in {p(self.TAUT_WINDOW_S):.1f} s",
            )

    def _approach(self) -> None:
        jump = self.tension_n - self._prev_tension
        if math.isfinite(jump) and jump >= self.param(self.CONTACT_TENSION_N):
            why = f"tension jump {jump:.2f} N"
        elif self.gripper_contact:
            why = "gripper contact switch"
        elif math.isfinite(self.range_m) and self.range_m <= self.param(self.CAPTURE_RANGE_M):
            why = f"target at {self.range_m:.2f} m"
        else:
            return
        self.contact = True
        self.set_tlm(self.CONTACT, True)
        self.emit(self.CONTACT_EVT, why=why)
        self._go(Mode.CAPTURE, why)

    def _capture(self, now: float, dwell: float) -> None:
        p = self.param
        if not self.wrapped:
            close = math.isfinite(self.range_m) and self.range_m <= p(self.WRAP_RANGE_M)
            spike = self._spike_s >= self.entered_s - 0.5  # in CAPTURE or the one entering
            why = ""
            if self.gripper_contact:
                why = "gripper contact switch"
            elif spike and close:
                why = f"contact spike and target at {self.range_m:.2f} m"
            elif close and self.tether is None:  # no load pin: no spike to wait for
                why = f"target at {self.range_m:.2f} m (no tension sensor)"
            if why:
                self.wrapped = True
                self.set_tlm(self.WRAPPED, True)
                self.emit(self.WRAP_EVT, why=why)
        if self.wrapped and self.gripper is not None:
            if not self._engaged:
                result = self.gripper.engage()
                self._engaged = result.ok
                if not result.ok:
                    self.emit(self.GRIPPER_FAILED, reason=result.fault.value)
            t = self.gripper.read_telemetry()
            if t.valid and t.latched:
                self.latched = True
                self.set_tlm(self.LATCHED_FLAG, True)
                self._go(Mode.LATCHED, f"gripper latched ({t.engaged_fraction:.2f} engaged)")
                return
        if self.wrapped and self.gripper is None and p(self.LATCH_WITHOUT_GRIPPER):
            self.latched = True
            self.set_tlm(self.LATCHED_FLAG, True)
            self._go(Mode.LATCHED, "wrapped (no gripper device: LATCH_WITHOUT_GRIPPER)")
            return
        if dwell >= p(self.CAPTURE_TIMEOUT_S):
            self.emit(self.CAPTURE_ABORT, t=dwell)
            self.wrapped = self._engaged = False
            self._go(Mode.APPROACH, "capture timed out")

    def _check_latch(self, now: float) -> None:
        if self.gripper is None or now - self._last_latch_check < self.param(self.LATCH_CHECK_S):
            return
        self._last_latch_check = now
        t = self.gripper.read_telemetry()
        if t.valid and not t.latched and not t.stepping and self.latched:
            self.latched = False
            self.set_tlm(self.LATCHED_FLAG, False)
            self.emit(self.LATCH_LOST)
            self.core.modes.request(Mode.SAFE, "capture: gripper latch lost")
