"""UHF radio emulator (serial KISS + SMACK): packet passthrough, RSSI, beacon, TX power.

Over the air: packets the host sends are handed to ``on_air_tx(packet, tx_power_dbm)``
(or kept in ``air_out``); ``deliver(packet, rssi_dbm)`` puts a packet "received over the
air" on the serial line to the host. RSSI of a delivered packet, when not given, from a
free-space link budget: P_rx = P_tx + G_tx + G_rx − 20 log10(4π d f / c), d from
``PlantView.link_range_m`` *(assumed: 437 MHz, 30 dBm peer, 0 dBi + 10 dBi antennas)*.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from pydantic import BaseModel, ConfigDict, Field

from drivers import kiss
from drivers.errors import ProtocolError
from drivers.protocols import radio as rp
from sim.devices.base import Emulator
from sim.devices.plant import Plant

C_LIGHT = 299_792_458.0


class RadioParams(BaseModel):
    """Link budget and housekeeping *(assumed)*."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    frequency_hz: float = Field(default=437e6, gt=0.0)
    peer_tx_power_dbm: float = 30.0
    antenna_gain_dbi: float = 0.0
    peer_antenna_gain_dbi: float = 10.0
    noise_floor_dbm: float = -120.0
    tx_power_dbm: int = Field(default=27, ge=rp.TX_POWER_MIN_DBM, le=rp.TX_POWER_MAX_DBM)
    temperature_k: float = 295.0


class RadioEmulator(Emulator):
    """The radio's device side."""

    def __init__(
        self,
        plant: Plant,
        params: RadioParams | None = None,
        on_air_tx: Callable[[bytes, float], None] | None = None,
    ) -> None:
        super().__init__(plant)
        self.p = params or RadioParams()
        self.tx_power_dbm = self.p.tx_power_dbm
        self.beacon_enabled = False
        self.beacon_period_s = 10.0
        self.beacon_payload = b""
        self._next_beacon_s = math.inf
        self.on_air_tx = on_air_tx
        self.air_out: list[tuple[float, bytes]] = []
        self._to_host: list[tuple[int, bytes]] = []
        self.last_rssi_dbm = self.p.noise_floor_dbm
        self.sent = 0
        self.received = 0

    def _transmit(self, packet: bytes) -> None:
        self.sent += 1
        if self.on_air_tx is not None:
            self.on_air_tx(packet, float(self.tx_power_dbm))
        else:
            self.air_out.append((self.plant.t_s(), packet))

    def link_rssi_dbm(self) -> float:
        """Free-space received power from the peer, dBm."""
        d = max(self.plant.link_range_m(), 1.0)
        fspl = 20.0 * math.log10(4.0 * math.pi * d * self.p.frequency_hz / C_LIGHT)
        p = self.p
        return p.peer_tx_power_dbm + p.peer_antenna_gain_dbi + p.antenna_gain_dbi - fspl

    def deliver(self, packet: bytes, rssi_dbm: float | None = None) -> None:
        """A packet arrives over the air; it goes to the host on the next service."""
        rssi = self.link_rssi_dbm() if rssi_dbm is None else rssi_dbm
        self.last_rssi_dbm = float(self.telemetry_filter({"rssi_dbm": rssi})["rssi_dbm"])
        self.received += 1
        self._to_host.append((kiss.KissCommand.DATA, bytes(packet)))

    def step(self, t_s: float, dt_s: float) -> None:
        """Beacon transmissions due in the step."""
        while self.beacon_enabled and self._next_beacon_s <= t_s + dt_s:
            self._transmit(self.beacon_payload)
            self._next_beacon_s += self.beacon_period_s

    def take_unsolicited(self) -> list[tuple[int, bytes]]:
        """Received packets for the host."""
        out, self._to_host = self._to_host, []
        return out

    def _status(self) -> bytes:
        return rp.encode_status(rp.StatusMsg(
            self.last_rssi_dbm, self.p.noise_floor_dbm, self.tx_power_dbm,
            self.beacon_enabled, self.beacon_period_s, self.sent, self.received,
            self.p.temperature_k,
        ))  # fmt: skip

    def handle_frame(self, frame: kiss.KissFrame) -> list[tuple[int, bytes]]:
        """Data → transmit; SetHardware → control reply."""
        if frame.port != 0:
            return []
        if frame.command == kiss.KissCommand.DATA:
            if frame.data:
                self._transmit(frame.data)
            return []
        if frame.command != kiss.KissCommand.SET_HARDWARE:
            return []
        try:
            sub, seq, args = rp.decode_control(frame.data)
        except ProtocolError:
            return []
        hw = kiss.KissCommand.SET_HARDWARE
        if sub == rp.GET_STATUS:
            return [(hw, rp.encode_control(rp.STATUS, seq, self._status()))]
        ok = False
        if sub == rp.SET_TX_POWER and len(args) == 1:
            power = int.from_bytes(args, "little", signed=True)
            ok = rp.TX_POWER_MIN_DBM <= power <= rp.TX_POWER_MAX_DBM
            self.tx_power_dbm = power if ok else self.tx_power_dbm
        elif sub == rp.SET_BEACON:
            try:
                enabled, period, payload = rp.decode_beacon(args)
            except ProtocolError:
                enabled, period, payload = False, 0.0, b""
            ok = rp.BEACON_PERIOD_MIN_S <= period <= rp.BEACON_PERIOD_MAX_S
            if ok:
                self.beacon_enabled, self.beacon_period_s = enabled, period
                self.beacon_payload = payload
                self._next_beacon_s = self.plant.t_s() + period if enabled else math.inf
        return [(hw, rp.encode_control(rp.ACK, seq, bytes([sub, 0 if ok else 1])))]
