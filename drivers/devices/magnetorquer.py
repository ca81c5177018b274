"""Magnetorquer driver (CAN: MTQ_CMD → MTQ_TLM).

The board drives coil currents; the driver converts dipole ↔ current with the coil
constant ``am2_per_a`` (A·m² per A, = turns × area × core gain; *assumed* 0.8 A·m²/A with
0.25 A maximum, i.e. 0.2 A·m² per axis).
"""

from __future__ import annotations

import math

import numpy as np

from drivers.can.codec import CanCodec
from drivers.devices.can_common import NAN, CanDriver, Checked, finite
from drivers.link import Clock, LinkPolicy
from hal.devices.magnetorquer import MagnetorquerTelemetry
from hal.health import CommandResult
from hal.transport import CanBus

_AXES = ("CurrentX", "CurrentY", "CurrentZ")


class MagnetorquerDriver(CanDriver):
    """``hal.devices.Magnetorquers`` over CAN."""

    REPLIES = ("MTQ_TLM",)

    def __init__(
        self,
        bus: CanBus,
        node: int,
        clock: Clock,
        policy: LinkPolicy | None = None,
        configure_filters: bool = True,
        codec: CanCodec | None = None,
        am2_per_a: float = 0.8,
        max_dipole_am2: float = 0.2,
    ) -> None:
        super().__init__(bus, node, clock, policy, configure_filters, codec)
        if not am2_per_a > 0.0:
            raise ValueError(f"am2_per_a={am2_per_a!r}: expected > 0")
        self.am2_per_a = am2_per_a
        self.max_dipole_am2 = max_dipole_am2

    def _telemetry(self, c: Checked) -> MagnetorquerTelemetry:
        s = c.signals
        current = np.array([s.get(k, NAN) for k in _AXES])
        sat = int(s["Saturated"]) if finite(s.get("Saturated", NAN)) else 0
        return MagnetorquerTelemetry(
            t_s=c.t_s,
            valid=c.valid and bool(s),
            fault=c.fault,
            flags=c.flags,
            m_B_am2=current * self.am2_per_a,
            current_a=current,
            saturated=(bool(sat & 1), bool(sat & 2), bool(sat & 4)),
        )

    def set_dipole_am2(self, m_B_am2: np.ndarray) -> CommandResult:
        """Command dipole (3,) A·m²; each axis within ±``max_dipole_am2``."""
        m = np.asarray(m_B_am2, dtype=float)
        if m.shape != (3,):
            return self._rejected(f"m_B_am2={m_B_am2!r}: expected 3 finite values")
        mx, my, mz = m.tolist()
        if not (math.isfinite(mx) and math.isfinite(my) and math.isfinite(mz)):
            return self._rejected(f"m_B_am2={m_B_am2!r}: expected 3 finite values")
        lim = self.max_dipole_am2
        if abs(mx) > lim or abs(my) > lim or abs(mz) > lim:
            return self._rejected(
                f"m_B_am2={m.tolist()}: each axis must be within ±{self.max_dipole_am2} A·m²"
            )
        k = self.am2_per_a
        signals = {"CurrentX": mx / k, "CurrentY": my / k, "CurrentZ": mz / k, "Action": 1}
        c = self._check(
            self.link.exchange("MTQ_CMD", signals, "MTQ_TLM"),
            fault_signals=("Fault",),
        )
        return self._result(c)

    def read_telemetry(self) -> MagnetorquerTelemetry:
        """Coil currents, produced dipole, saturation."""
        return self._telemetry(
            self._check(
                self.link.exchange("MTQ_CMD", {"Action": 0}, "MTQ_TLM"), fault_signals=("Fault",)
            )
        )
