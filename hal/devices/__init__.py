"""One protocol per device kind, and the readings each returns.

Every reading is a frozen dataclass with ``t_s`` (host clock time the reply arrived,
seconds), ``valid`` (False: do not use the values; they are NaN), ``fault`` (why not
valid) and ``flags`` (names of fields found out of range). Units are in field names.
"""

from hal.devices.base import Reading
from hal.devices.battery import Battery, BatteryTelemetry
from hal.devices.imu import Imu, ImuReading
from hal.devices.magnetorquer import Magnetorquers, MagnetorquerTelemetry
from hal.devices.nozzle import NozzleChip, NozzleTelemetry
from hal.devices.radio import RadioPacket, RadioStatus, UhfRadio
from hal.devices.valve import InflatableValve, ValveState, ValveTelemetry
from hal.devices.vision import DepthFrame, PointCloud, PoseReading, VisionBoard
from hal.devices.wheel import ReactionWheel, WheelMode, WheelTelemetry

__all__ = [
    "Battery",
    "BatteryTelemetry",
    "DepthFrame",
    "Imu",
    "ImuReading",
    "InflatableValve",
    "MagnetorquerTelemetry",
    "Magnetorquers",
    "NozzleChip",
    "NozzleTelemetry",
    "PointCloud",
    "PoseReading",
    "RadioPacket",
    "RadioStatus",
    "ReactionWheel",
    "Reading",
    "UhfRadio",
    "ValveState",
    "ValveTelemetry",
    "VisionBoard",
    "WheelMode",
    "WheelTelemetry",
]
