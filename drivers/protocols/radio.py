"""UHF radio messages: KISS with SMACK CRC on the host ↔ radio serial line.

- KISS DATA frames (command 0, port 0) carry packets: host → radio = transmit over the
  air; radio → host = a packet received over the air (unsolicited).
- KISS SetHardware frames (command 6, port 0) carry the control protocol, body =
  ``sub`` (u8), ``seq`` (u8), arguments; little-endian:

| sub | direction | arguments |
|---|---|---|
| 0x01 SET_TX_POWER | host → radio | power i8 dBm |
| 0x02 SET_BEACON | host → radio | enabled u8, period u32 ms, payload bytes |
| 0x03 GET_STATUS | host → radio | — |
| 0x80 ACK | radio → host | request sub u8, result u8 (0 ok, 1 refused) |
| 0x83 STATUS | radio → host | see below |

STATUS arguments: rssi i16 (0.1 dBm), noise floor i16 (0.1 dBm), tx power i8 dBm,
beacon u8, beacon period u32 ms, packets sent u32, packets received u32, temperature
u16 (0.01 K).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from drivers.errors import MessageError

SET_TX_POWER = 0x01
SET_BEACON = 0x02
GET_STATUS = 0x03
ACK = 0x80
STATUS = 0x83

#: TX power range the radio accepts, dBm.
TX_POWER_MIN_DBM = 0
TX_POWER_MAX_DBM = 33
#: Beacon period range, seconds.
BEACON_PERIOD_MIN_S = 1.0
BEACON_PERIOD_MAX_S = 3600.0
MAX_PACKET = 1024

_STATUS = struct.Struct("<hhbBIIIH")


@dataclass(frozen=True, slots=True)
class StatusMsg:
    """Decoded STATUS (physical units)."""

    rssi_dbm: float
    noise_floor_dbm: float
    tx_power_dbm: int
    beacon_enabled: bool
    beacon_period_s: float
    packets_sent: int
    packets_received: int
    temperature_k: float


def encode_status(m: StatusMsg) -> bytes:
    """STATUS arguments."""
    return _STATUS.pack(
        round(max(min(m.rssi_dbm, 3276.7), -3276.8) * 10),
        round(max(min(m.noise_floor_dbm, 3276.7), -3276.8) * 10),
        int(m.tx_power_dbm),
        int(m.beacon_enabled),
        round(m.beacon_period_s * 1000),
        m.packets_sent & 0xFFFFFFFF,
        m.packets_received & 0xFFFFFFFF,
        round(min(max(m.temperature_k, 0.0), 655.35) * 100),
    )


def decode_status(args: bytes) -> StatusMsg:
    """STATUS arguments → StatusMsg."""
    if len(args) != _STATUS.size:
        raise MessageError(f"STATUS of {len(args)} bytes, expected {_STATUS.size}")
    rssi, noise, txp, beacon, period, sent, recv, temp = _STATUS.unpack(args)
    return StatusMsg(rssi / 10, noise / 10, txp, bool(beacon), period / 1000, sent, recv,
                     temp / 100)  # fmt: skip


def encode_control(sub: int, seq: int, args: bytes = b"") -> bytes:
    """SetHardware body."""
    return bytes([sub & 0xFF, seq & 0xFF]) + args


def decode_control(body: bytes) -> tuple[int, int, bytes]:
    """SetHardware body → (sub, seq, args)."""
    if len(body) < 2:
        raise MessageError(f"control body of {len(body)} bytes, expected at least 2")
    return body[0], body[1], body[2:]


def encode_beacon(enabled: bool, period_s: float, payload: bytes) -> bytes:
    """SET_BEACON arguments."""
    return struct.pack("<BI", int(enabled), round(period_s * 1000)) + payload


def decode_beacon(args: bytes) -> tuple[bool, float, bytes]:
    """SET_BEACON arguments → (enabled, period_s, payload)."""
    if len(args) < 5:
        raise MessageError(f"SET_BEACON of {len(args)} bytes, expected at least 5")
    enabled, period_ms = struct.unpack_from("<BI", args)
    return bool(enabled), period_ms / 1000, args[5:]
