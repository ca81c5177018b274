"""Fault injection, configurable per device.

Documented effect of each fault on the driver side (tested in ``tests/sim/devices``):

- ``dead``: the emulator ignores every request → the driver reports ``Fault.TIMEOUT``
  after its retries, and the link goes ``NOT_RESPONDING`` after ``not_responding_after``
  failed exchanges (then one attempt per exchange until the device answers again).
- ``drop_probability``: a reply is discarded → the driver retries; ``Fault.TIMEOUT``
  only when every attempt was lost.
- ``corrupt_probability``: one bit of an encoded reply is flipped → the frame is dropped
  by the CRC (``corrupt_frames``), the driver retries; ``Fault.CORRUPT`` when all fail.
- ``garbage_probability``: random bytes before a reply (serial) → dropped and counted in
  ``garbage_bytes``; the stream resynchronises and the reply still decodes.
- ``delay_s``: each reply is held that long on the emulator's clock → within the driver's
  wait nothing is lost; beyond it (always in lock-step SITL, where the clock stands still
  during an exchange) ``Fault.TIMEOUT``, and the late reply is counted in
  ``stale_replies`` and never taken for the answer to a later request.
- ``stuck``: a field held at a value (None: at its first value) → passed on (a driver
  cannot tell), flagged ``OUT_OF_RANGE`` and invalid when outside the valid range.
- ``noise``: Gaussian noise (std, field units) added to a field → passed on; flagged
  when it leaves the valid range.

Field names are the telemetry names of the device (CAN: DBC signal names such as
``"Speed"``; vision: ``"r_C_m"``, ``"depth_m"``; radio: ``"rssi_dbm"``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field


class FaultConfig(BaseModel):
    """Faults of one device (all off by default)."""

    model_config = ConfigDict(extra="forbid")

    dead: bool = False
    drop_probability: float = Field(default=0.0, ge=0.0, le=1.0)
    corrupt_probability: float = Field(default=0.0, ge=0.0, le=1.0)
    garbage_probability: float = Field(default=0.0, ge=0.0, le=1.0)
    delay_s: float = Field(default=0.0, ge=0.0)
    stuck: dict[str, float | list[float] | None] = Field(default_factory=dict)
    noise: dict[str, float] = Field(default_factory=dict)
    seed: int = 0


class FaultInjector:
    """Applies a ``FaultConfig``: to telemetry values (``telemetry``) and to encoded
    replies (``outgoing``). Deterministic for a given seed."""

    def __init__(self, config: FaultConfig | None = None) -> None:
        self.config = config or FaultConfig()
        self.rng = np.random.default_rng(self.config.seed)
        self._stuck_values: dict[str, Any] = {}
        self.dropped = 0
        self.corrupted = 0

    @property
    def dead(self) -> bool:
        """The device ignores everything."""
        return self.config.dead

    def telemetry(self, fields: dict[str, Any]) -> dict[str, Any]:
        """``fields`` with stuck values and noise applied (a new dict)."""
        cfg = self.config
        if not cfg.stuck and not cfg.noise:
            return fields
        out = dict(fields)
        for name, std in cfg.noise.items():
            if name in out:
                v = np.asarray(out[name], dtype=float)
                noisy = v + self.rng.normal(0.0, std, v.shape)
                out[name] = float(noisy) if noisy.ndim == 0 else noisy
        for name, value in cfg.stuck.items():
            if name in out:
                if value is None:
                    value = self._stuck_values.setdefault(name, out[name])
                out[name] = value
        return out

    def outgoing(self, data: bytes) -> bytes | None:
        """An encoded reply after drop / corrupt / garbage (None: dropped)."""
        cfg = self.config
        if cfg.drop_probability and self.rng.random() < cfg.drop_probability:
            self.dropped += 1
            return None
        if cfg.corrupt_probability and self.rng.random() < cfg.corrupt_probability and data:
            self.corrupted += 1
            buf = bytearray(data)
            bit = int(self.rng.integers(0, 8 * len(buf)))
            buf[bit // 8] ^= 1 << (bit % 8)
            data = bytes(buf)
        if cfg.garbage_probability and self.rng.random() < cfg.garbage_probability:
            n = int(self.rng.integers(1, 32))
            data = self.rng.integers(0, 256, n, dtype=np.uint8).tobytes() + data
        return data
