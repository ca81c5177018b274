"""IMU driver (CAN FD: IMU_REQ → IMU_TLM, 32 bytes)."""

from __future__ import annotations

import numpy as np

from drivers.devices.can_common import NAN, CanDriver
from hal.devices.imu import ImuReading


class ImuDriver(CanDriver):
    """``hal.devices.Imu`` over CAN FD. Status bits (gyro/magnetometer fault) make the
    reading invalid with ``Fault.DEVICE_ERROR``."""

    REPLIES = ("IMU_TLM",)

    def read(self) -> ImuReading:
        """One sample."""
        c = self._check(self.link.exchange("IMU_REQ", {}, "IMU_TLM"), fault_signals=("Status",))
        s = c.signals
        return ImuReading(
            t_s=c.t_s,
            valid=c.valid and bool(s),
            fault=c.fault,
            flags=c.flags,
            w_B_radps=np.array((s.get("RateX", NAN), s.get("RateY", NAN), s.get("RateZ", NAN))),
            b_B_t=np.array((s.get("FieldX", NAN), s.get("FieldY", NAN), s.get("FieldZ", NAN))),
            temperature_k=s.get("Temperature", NAN),
        )
