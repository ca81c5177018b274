"""One driver per device (see ``drivers/README.md`` for buses and construction)."""

from drivers.devices.battery import BatteryDriver
from drivers.devices.imu import ImuDriver
from drivers.devices.magnetorquer import MagnetorquerDriver
from drivers.devices.nozzle import NozzleDriver
from drivers.devices.radio import RadioDriver
from drivers.devices.valve import ValveDriver
from drivers.devices.vision import VisionDriver
from drivers.devices.wheel import ReactionWheelDriver

__all__ = [
    "BatteryDriver",
    "ImuDriver",
    "MagnetorquerDriver",
    "NozzleDriver",
    "RadioDriver",
    "ReactionWheelDriver",
    "ValveDriver",
    "VisionDriver",
]
