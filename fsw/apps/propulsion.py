"""Propulsion: tether tension keeping, trajectory corrections, Δv and propellant budget.

The MEMS chip has 4 nozzles on the tethered face (SPEC.md §2), so any firing pushes the
module away from its tether attachment: during SEPARATION and APPROACH the app fires
short pulses of all four nozzles whenever the tether tension (``tether.tension`` on the
bus, from the capture sequencer's load-pin readings) drops below ``TAUT_TENSION_N`` (at
most one every ``TENSION_MIN_INTERVAL_S``);
without a tension sensor it pulses open-loop every ``TENSION_PERIOD_S``.

Why pulses and not a held tension: all four nozzles give 0.5 N and ``g0 Isp`` = 5.88 m/s,
so the 60 g of propellant pay 0.5 N for 0.71 s in all. An unspun star is tensioned only
while a module thrusts; holding 0.5 N for 1 s would take 85 g, a mean of 0.05 N for 1 s
(10 % duty) 8.5 g. A 2 ms pulse (0.17 g of propellant, 0.77 mm/s of Δv) is transmitted
to the load pin by a taut tether, which is the capture sequencer's separation test
(``capture.TAUT_RESPONSES`` such samples): three pulses, 0.51 g. Keeping the tether taut
through a 15 s approach at one pulse per ``TENSION_MIN_INTERVAL_S`` costs about 30 × 0.17
g = 5 g, inside what is above ``RESERVE_KG``.

Budget (Tsiolkovsky, SPEC.md §2): a firing of thrust ``F`` for ``t`` seconds uses
``dm = F t / (g0 Isp)`` of propellant and gives ``Δv = g0 Isp ln(m / (m − dm))`` with
``m`` the current mass. What is left can give at most
``Δv_max = g0 Isp ln(m / (m − m_prop,left))`` (≈ 0.28 m/s at the start with the study's
Isp = 0.6 s, 1.3 kg wet and 60 g of propellant). Every firing is booked after the chip
accepted it; one the budget cannot pay is refused before anything is sent
(``BUDGET_REFUSED`` event, the command fails). Tension-keeping pulses never dig into
the last ``RESERVE_KG`` (kept for trajectory corrections). Every ``CHECK_PERIOD_S`` after
a first firing the chip is asked which nozzles are open: open ones while no pulse runs
are stuck open (``STUCK_OPEN``, SAFE).
"""

from __future__ import annotations

import math

from fsw.apps.topics import TENSION_TOPIC
from fsw.core.commands import Arg, CommandArgs, CommandError, command
from fsw.core.component import Component
from fsw.core.events import EventSpec, Severity
from fsw.core.executive import FlightCore
from fsw.core.modes import Mode
from fsw.core.parameters import ParameterSpec
from fsw.core.telemetry import TelemetrySpec, TlmType
from hal.devices.nozzle import NOZZLE_COUNT, NozzleChip

G0 = 9.80665  # standard gravity, m/s² (defines Isp in seconds)
MAX_PULSE_S = 6.5535  # longest pulse one command carries (wire range of the chip)
ALL_NOZZLES = (1 << NOZZLE_COUNT) - 1


class DeltaVArgs(CommandArgs):
    dv_mps: float = Arg(gt=0.0, le=10.0, units="m/s", description="Δv along the thrust axis")


class FireArgs(CommandArgs):
    mask: int = Arg(ge=1, le=ALL_NOZZLES, description="nozzles (bit i = nozzle i)")
    pulse_s: float = Arg(gt=0.0, le=MAX_PULSE_S, units="s", description="pulse length")


class EnableArgs(CommandArgs):
    enabled: bool = Arg(description="tension keeping on/off")


class Propulsion(Component):
    """The nozzle chip's user (see module docstring)."""

    NAME = "propulsion"
    ID = 0x21
    DESCRIPTION = "tension keeping, Δv corrections, Tsiolkovsky budget"

    ISP_S = ParameterSpec(1, 0.6, ge=0.01, le=1000.0, units="s", description="SPEC.md §2")
    WET_MASS_KG = ParameterSpec(2, 1.3, ge=0.1, le=10.0, units="kg")
    PROPELLANT_KG = ParameterSpec(3, 0.06, ge=0.0, le=1.0, units="kg")
    NOZZLE_THRUST_N = ParameterSpec(4, 0.125, ge=0.0, le=10.0, units="N", description="0.5/4")
    TAUT_TENSION_N = ParameterSpec(5, 0.05, ge=0.0, le=100.0, units="N")
    TENSION_PULSE_S = ParameterSpec(6, 0.002, ge=0.0001, le=1.0, units="s")
    TENSION_PERIOD_S = ParameterSpec(7, 2.0, ge=0.1, le=600.0, units="s")
    RESERVE_KG = ParameterSpec(8, 0.02, ge=0.0, le=1.0, units="kg")
    TENSION_KEEPING = ParameterSpec(9, True, description="fire to keep the tether taut")
    CHECK_PERIOD_S = ParameterSpec(10, 2.0, ge=0.1, le=600.0, units="s")
    TENSION_MIN_INTERVAL_S = ParameterSpec(
        11, 0.5, ge=0.0, le=600.0, units="s", description="between closed-loop tension pulses"
    )

    PROPELLANT_USED = TelemetrySpec(1, TlmType.F64, "kg", "propellant used")
    DV_USED = TelemetrySpec(2, TlmType.F64, "m/s", "Δv given so far")
    DV_REMAINING = TelemetrySpec(3, TlmType.F64, "m/s", "Δv the propellant left can give")
    MASS = TelemetrySpec(4, TlmType.F64, "kg", "current module mass")
    FIRINGS = TelemetrySpec(5, TlmType.U64, "", "firings booked")
    REFUSED = TelemetrySpec(6, TlmType.U64, "", "firings refused by the budget")

    FIRED = EventSpec(1, Severity.INFO, "fired mask {mask} for {pulse_s:.4f} s: Δv {dv:.5f} m/s")
    BUDGET_REFUSED = EventSpec(
        2, Severity.WARNING, "firing refused: needs {need_kg:.6f} kg, {left_kg:.6f} kg left"
    )
    FIRE_FAILED = EventSpec(3, Severity.WARNING, "nozzle chip refused firing: {reason}")
    STUCK_OPEN = EventSpec(4, Severity.ERROR, "nozzles {mask} open with no firing commanded: SAFE")

    def __init__(self, core: FlightCore, nozzle: NozzleChip | None) -> None:
        super().__init__(core.services)
        self.core = core
        self.nozzle = nozzle
        self.used_kg = 0.0
        self.dv_used = 0.0
        self.firings = 0
        self.refused = 0
        self._busy_until = -math.inf
        self._last_open_loop = -math.inf
        self._queue: list[tuple[int, float]] = []
        self._last_check = -math.inf
        self.tension_n = math.nan
        self._tension = core.bus.subscribe(core.bus.topic(TENSION_TOPIC, float), depth=1)
        self._publish_budget()

    # ---------------------------------------------------------------- budget
    def mass_kg(self) -> float:
        """Current mass (wet mass less the propellant used), kg."""
        return self.param(self.WET_MASS_KG) - self.used_kg

    def propellant_left_kg(self) -> float:
        """Propellant left, kg."""
        return max(self.param(self.PROPELLANT_KG) - self.used_kg, 0.0)

    def exhaust_speed(self) -> float:
        """``g0 Isp``, m/s."""
        return G0 * self.param(self.ISP_S)

    def dv_remaining(self) -> float:
        """Δv the propellant left can still give, m/s (Tsiolkovsky)."""
        m, left = self.mass_kg(), self.propellant_left_kg()
        return self.exhaust_speed() * math.log(m / (m - left)) if left > 0.0 else 0.0

    def propellant_for_dv(self, dv_mps: float) -> float:
        """Propellant a Δv costs from the current mass, kg: ``m (1 − e^(−Δv / g0 Isp))``."""
        return self.mass_kg() * -math.expm1(-dv_mps / self.exhaust_speed())

    def _publish_budget(self) -> None:
        self.set_tlm(self.PROPELLANT_USED, self.used_kg)
        self.set_tlm(self.DV_USED, self.dv_used)
        self.set_tlm(self.DV_REMAINING, self.dv_remaining())
        self.set_tlm(self.MASS, self.mass_kg())

    def _refuse(self, need_kg: float, left_kg: float) -> str:
        self.refused += 1
        self.set_tlm(self.REFUSED, self.refused)
        self.emit(self.BUDGET_REFUSED, need_kg=need_kg, left_kg=left_kg)
        return f"needs {need_kg:.6f} kg of propellant, {left_kg:.6f} kg left"

    def fire(self, mask: int, pulse_s: float, reserve_kg: float = 0.0) -> str | None:
        """Fire ``mask`` for ``pulse_s`` if the budget pays; None on success, else why not."""
        if self.nozzle is None:
            return "no nozzle chip"
        thrust = bin(mask).count("1") * self.param(self.NOZZLE_THRUST_N)
        dm = thrust * pulse_s / self.exhaust_speed()
        left = self.propellant_left_kg() - reserve_kg
        if dm > left * (1.0 + 1e-12):
            return self._refuse(dm, max(left, 0.0))
        result = self.nozzle.fire(mask, pulse_s)
        if not result.ok:
            self.emit(self.FIRE_FAILED, reason=f"{result.fault.value} {result.detail}".strip())
            return f"nozzle chip: {result.fault.value}"
        m = self.mass_kg()
        dm = min(dm, self.propellant_left_kg())
        dv = self.exhaust_speed() * math.log(m / (m - dm)) if dm > 0.0 else 0.0
        self.used_kg += dm
        self.dv_used += dv
        self.firings += 1
        self._busy_until = self.clock.now_ns() * 1e-9 + pulse_s
        self.set_tlm(self.FIRINGS, self.firings)
        self._publish_budget()
        self.emit(self.FIRED, mask=mask, pulse_s=pulse_s, dv=dv)
        return None

    def _quantize(self, pulse_s: float) -> float:
        """``pulse_s`` on the chip's 0.1 ms grid, rounded down if rounding to nearest would
        use more propellant than is left."""
        thrust = NOZZLE_COUNT * self.param(self.NOZZLE_THRUST_N)
        q = round(pulse_s, 4)
        if q * thrust / self.exhaust_speed() > self.propellant_left_kg():
            q = math.floor(pulse_s * 1e4) / 1e4
        return max(q, 0.0001)

    # ---------------------------------------------------------------- commands
    @command(1, DeltaVArgs)
    def delta_v(self, args: DeltaVArgs) -> str:
        """Trajectory correction: Δv along the thrust axis (all nozzles), budget-checked."""
        dv_max = self.dv_remaining()
        if args.dv_mps > dv_max * (1.0 + 1e-12):
            raise CommandError(
                self._refuse(self.propellant_for_dv(args.dv_mps), self.propellant_left_kg())
                + f" (Δv {args.dv_mps} m/s > {dv_max:.6f} m/s possible)"
            )
        dm = min(self.propellant_for_dv(args.dv_mps), self.propellant_left_kg())
        total_s = dm * self.exhaust_speed() / (NOZZLE_COUNT * self.param(self.NOZZLE_THRUST_N))
        pulses = []
        while total_s > 1e-9:
            pulses.append(min(total_s, MAX_PULSE_S))
            total_s -= pulses[-1]
        first, rest = self._quantize(pulses[0]), pulses[1:]
        why = self.fire(ALL_NOZZLES, first)
        if why is not None:
            raise CommandError(why)
        self._queue.extend((ALL_NOZZLES, p) for p in rest)
        return f"Δv {args.dv_mps} m/s in {len(pulses)} pulse(s)"

    @command(2, FireArgs)
    def fire_pulse(self, args: FireArgs) -> str:
        """One pulse of the nozzles in ``mask`` (budget-checked)."""
        why = self.fire(args.mask, args.pulse_s)
        if why is not None:
            raise CommandError(why)
        return f"fired {args.mask} for {args.pulse_s} s"

    def _stuck_open(self, now: float) -> bool:
        """A chip that reports open nozzles while no pulse is running: stuck open."""
        assert self.nozzle is not None
        t = self.nozzle.read_telemetry()
        if not (t.valid and t.firing_mask) or now < self._busy_until + 0.1:
            return False
        if self.core.modes.mode is not Mode.SAFE:
            self.emit(self.STUCK_OPEN, mask=t.firing_mask)
            self.core.modes.request(Mode.SAFE, f"propulsion: nozzles {t.firing_mask} stuck open")
        return True

    # ---------------------------------------------------------------- the task
    def step(self) -> None:
        """Queued pulses, then tension keeping in SEPARATION and APPROACH."""
        now = self.clock.now_ns() * 1e-9
        sample = self._tension.pop()
        if sample is not None:
            self.tension_n = sample
        if now < self._busy_until:
            return
        if self.nozzle is not None and now - self._last_check >= self.param(self.CHECK_PERIOD_S):
            self._last_check = now
            if self.firings and self._stuck_open(now):
                return
        if self._queue:
            mask, pulse = self._queue.pop(0)
            if self.fire(mask, self._quantize(pulse)) is not None:
                self._queue.clear()
            return
        if self.core.modes.mode not in (Mode.SEPARATION, Mode.APPROACH):
            return
        if not self.param(self.TENSION_KEEPING):
            return
        if math.isfinite(self.tension_n):
            if self.tension_n >= self.param(self.TAUT_TENSION_N):
                return
            if now - self._last_open_loop < self.param(self.TENSION_MIN_INTERVAL_S):
                return
        elif now - self._last_open_loop < self.param(self.TENSION_PERIOD_S):
            return
        self._last_open_loop = now
        self.fire(ALL_NOZZLES, self.param(self.TENSION_PULSE_S), self.param(self.RESERVE_KG))
