"""UHF transceiver: packets in and out, beacon mode, TX power, RSSI."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from hal.devices.base import Device, Reading
from hal.health import CommandResult


@dataclass(frozen=True, slots=True)
class RadioPacket:
    """One packet received over the air, ``t_s`` host time it was read from the radio."""

    data: bytes
    t_s: float


@dataclass(frozen=True, slots=True, kw_only=True)
class RadioStatus(Reading):
    """Radio housekeeping.

    ``rssi_dbm``: signal strength of the last received packet (dBm); ``noise_floor_dbm``;
    ``tx_power_dbm``: configured output power; ``beacon_enabled`` and
    ``beacon_period_s``; packet counters since power-up; ``temperature_k`` PA temperature.
    """

    rssi_dbm: float = float("nan")
    noise_floor_dbm: float = float("nan")
    tx_power_dbm: float = float("nan")
    beacon_enabled: bool = False
    beacon_period_s: float = float("nan")
    packets_sent: int = 0
    packets_received: int = 0
    temperature_k: float = float("nan")


class UhfRadio(Device, Protocol):
    """The UHF radio."""

    def send_packet(self, data: bytes) -> CommandResult:
        """Queue ``data`` for transmission over the air."""
        ...

    def receive_packets(self) -> list[RadioPacket]:
        """Packets received over the air since the last call (oldest first)."""
        ...

    def read_status(self) -> RadioStatus:
        """Housekeeping (RSSI, TX power, beacon, counters)."""
        ...

    def set_tx_power_dbm(self, power_dbm: float) -> CommandResult:
        """Set the output power, dBm."""
        ...

    def set_beacon(self, enabled: bool, period_s: float, payload: bytes) -> CommandResult:
        """Beacon mode: the radio itself sends ``payload`` every ``period_s`` seconds."""
        ...
