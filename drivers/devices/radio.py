"""UHF radio driver (serial: KISS with SMACK CRC, ``drivers.protocols.radio``)."""

from __future__ import annotations

import math
from collections import deque

from drivers import kiss
from drivers.errors import ProtocolError
from drivers.link import Clock, HealthTracker, LinkPolicy
from drivers.protocols import radio as rp
from hal.devices.radio import RadioPacket, RadioStatus
from hal.health import CommandResult, DeviceHealth, Fault
from hal.transport import ByteStream, TransportError


class RadioDriver:
    """``hal.devices.UhfRadio`` over a byte stream.

    Control requests (SetHardware frames) follow the retry policy of ``drivers.link``;
    data frames are fire-and-forget in both directions. Received packets that arrive
    while the driver waits for a control reply are kept (up to ``max_rx_queue``; beyond
    that the oldest are dropped and counted in ``rx_overflow``) and returned by the next
    ``receive_packets``.
    """

    def __init__(
        self,
        stream: ByteStream,
        clock: Clock,
        policy: LinkPolicy | None = None,
        max_rx_queue: int = 256,
    ) -> None:
        self.stream = stream
        self.tracker = HealthTracker(clock, policy or LinkPolicy())
        self.decoder = kiss.KissDecoder(require_crc=True)
        self._rx: deque[RadioPacket] = deque(maxlen=max_rx_queue)
        self._ctrl: deque[tuple[int, int, bytes]] = deque()
        self._seq = 0
        self._counted = (0, 0)
        self.rx_overflow = 0

    @property
    def health(self) -> DeviceHealth:
        """Link counters and state."""
        return self.tracker.health

    def _fill(self, timeout_s: float | None = None) -> bool:
        wait = self.tracker.policy.timeout_s if timeout_s is None else timeout_s
        data = self.stream.read(4096, wait)
        if not data:
            return False
        for frame in self.decoder.feed(data):
            if frame.port != 0:
                continue
            if frame.command == kiss.KissCommand.DATA:
                if len(self._rx) == self._rx.maxlen:
                    self.rx_overflow += 1
                self._rx.append(RadioPacket(frame.data, self.tracker.clock()))
            elif frame.command == kiss.KissCommand.SET_HARDWARE:
                try:
                    self._ctrl.append(rp.decode_control(frame.data))
                except ProtocolError:
                    self.decoder.stats.errors += 1
        s = self.decoder.stats
        h = self.tracker.health
        h.corrupt_frames += s.errors - self._counted[0]
        h.garbage_bytes += s.garbage_bytes - self._counted[1]
        self._counted = (s.errors, s.garbage_bytes)
        return True

    def _exchange(self, sub: int, args: bytes, reply_sub: int) -> bytes | Fault:
        h = self.tracker.health
        corrupt_before = h.corrupt_frames
        for attempt in range(self.tracker.attempts):
            if attempt:
                h.retries += 1
            self._seq = (self._seq + 1) & 0xFF
            try:
                self.stream.write(
                    kiss.encode(rp.encode_control(sub, self._seq, args),
                                kiss.KissCommand.SET_HARDWARE, crc=True)
                )  # fmt: skip
                h.requests += 1
                for _ in range(self.tracker.policy.max_reads):
                    while self._ctrl:
                        rsub, rseq, rargs = self._ctrl.popleft()
                        if rseq == self._seq and rsub == reply_sub:
                            self.tracker.succeeded()
                            return rargs
                        h.stale_replies += 1
                    if not self._fill():
                        break
            except TransportError:
                self.tracker.failed(Fault.TRANSPORT)
                return Fault.TRANSPORT
            h.timeouts += 1
        fault = Fault.CORRUPT if h.corrupt_frames > corrupt_before else Fault.TIMEOUT
        self.tracker.failed(fault)
        return fault

    def _ack(self, sub: int, args: bytes) -> CommandResult:
        reply = self._exchange(sub, args, rp.ACK)
        if isinstance(reply, Fault):
            return CommandResult(False, self.tracker.clock(), reply)
        t = self.tracker.health.last_reply_t_s
        if len(reply) != 2 or reply[0] != sub:
            self.tracker.health.corrupt_frames += 1
            return CommandResult(False, t, Fault.CORRUPT, "malformed ACK")
        if reply[1] != 0:
            self.tracker.flag(Fault.DEVICE_ERROR)
            return CommandResult(False, t, Fault.DEVICE_ERROR, "radio refused the command")
        return CommandResult(True, t)

    def send_packet(self, data: bytes) -> CommandResult:
        """Transmit ``data`` (1..1024 bytes) over the air."""
        t = self.tracker.clock()
        if not 1 <= len(data) <= rp.MAX_PACKET:
            return CommandResult(
                False, t, Fault.REJECTED, f"packet of {len(data)} bytes, expected 1..1024"
            )
        try:
            self.stream.write(kiss.encode(bytes(data), kiss.KissCommand.DATA, crc=True))
        except TransportError as error:
            self.tracker.failed(Fault.TRANSPORT)
            return CommandResult(False, t, Fault.TRANSPORT, str(error))
        return CommandResult(True, t)

    def receive_packets(self) -> list[RadioPacket]:
        """Every packet received since the last call (reads what is pending, no waiting)."""
        for _ in range(self.tracker.policy.max_reads):
            try:
                if not self._fill(0.0):
                    break
            except TransportError:
                self.tracker.failed(Fault.TRANSPORT)
                break
        out = list(self._rx)
        self._rx.clear()
        return out

    def read_status(self) -> RadioStatus:
        """RSSI, power, beacon, counters."""
        reply = self._exchange(rp.GET_STATUS, b"", rp.STATUS)
        if isinstance(reply, Fault):
            return RadioStatus(t_s=self.tracker.clock(), valid=False, fault=reply)
        t = self.tracker.health.last_reply_t_s
        try:
            m = rp.decode_status(reply)
        except ProtocolError:
            self.tracker.health.corrupt_frames += 1
            return RadioStatus(t_s=t, valid=False, fault=Fault.CORRUPT)
        flags = []
        if not -200.0 <= m.rssi_dbm <= 30.0:
            flags.append("rssi_dbm")
        if not -200.0 <= m.noise_floor_dbm <= 0.0:
            flags.append("noise_floor_dbm")
        if not rp.TX_POWER_MIN_DBM <= m.tx_power_dbm <= rp.TX_POWER_MAX_DBM:
            flags.append("tx_power_dbm")
        if not 200.0 <= m.temperature_k <= 400.0:
            flags.append("temperature_k")
        if flags:
            self.tracker.flag(Fault.OUT_OF_RANGE)
        nan = float("nan")
        return RadioStatus(
            t_s=t,
            valid=not flags,
            fault=Fault.OUT_OF_RANGE if flags else Fault.NONE,
            flags=tuple(flags),
            rssi_dbm=nan if "rssi_dbm" in flags else m.rssi_dbm,
            noise_floor_dbm=nan if "noise_floor_dbm" in flags else m.noise_floor_dbm,
            tx_power_dbm=nan if "tx_power_dbm" in flags else float(m.tx_power_dbm),
            beacon_enabled=m.beacon_enabled,
            beacon_period_s=m.beacon_period_s,
            packets_sent=m.packets_sent,
            packets_received=m.packets_received,
            temperature_k=nan if "temperature_k" in flags else m.temperature_k,
        )

    def set_tx_power_dbm(self, power_dbm: float) -> CommandResult:
        """Output power, whole dBm within 0..33."""
        if not (
            math.isfinite(power_dbm)
            and power_dbm == int(power_dbm)
            and rp.TX_POWER_MIN_DBM <= power_dbm <= rp.TX_POWER_MAX_DBM
        ):
            return CommandResult(
                False, self.tracker.clock(), Fault.REJECTED,
                f"power_dbm={power_dbm!r}: expected a whole number of dBm in "
                f"{rp.TX_POWER_MIN_DBM}..{rp.TX_POWER_MAX_DBM}",
            )  # fmt: skip
        return self._ack(rp.SET_TX_POWER, int(power_dbm).to_bytes(1, "little", signed=True))

    def set_beacon(self, enabled: bool, period_s: float, payload: bytes) -> CommandResult:
        """Beacon mode (period 1..3600 s, payload up to 200 bytes)."""
        if (
            not (
                math.isfinite(period_s)
                and rp.BEACON_PERIOD_MIN_S <= period_s <= rp.BEACON_PERIOD_MAX_S
            )
            or len(payload) > 200
        ):
            return CommandResult(
                False, self.tracker.clock(), Fault.REJECTED,
                f"period_s={period_s!r} (expected 1..3600 s) or payload of {len(payload)} "
                "bytes (expected ≤ 200)",
            )  # fmt: skip
        return self._ack(rp.SET_BEACON, rp.encode_beacon(enabled, period_s, payload))
