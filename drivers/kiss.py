"""KISS framing (TNC host protocol), with the optional SMACK CRC-16.

A KISS frame is ``FEND, command, data…, FEND`` where FEND = 0xC0 and, inside, 0xC0 is
sent as ``FESC TFEND`` (0xDB 0xDC) and 0xDB as ``FESC TFESC`` (0xDB 0xDD). The command
byte holds the port in its high nibble and the command in its low nibble
(0 data, 1 TXDELAY, 2 P, 3 SlotTime, 4 TXtail, 5 FullDuplex, 6 SetHardware; 0xFF Return).

SMACK ("Stuttgart Modified Amateur-radio-CRC-KISS") sets bit 7 of the command byte and
appends a CRC-16 over command byte and data, low byte first. The CRC is CRC-16/ARC
(crcmod predefined ``"crc-16"``: polynomial 0x8005 reflected, initial value 0, check value
0xBB3D). With SMACK the port is limited to 0..7.

Used by the UHF radio link (``drivers.devices.radio``) and by the ground segment.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import crcmod.predefined

from drivers.errors import KissError

FEND = 0xC0
FESC = 0xDB
TFEND = 0xDC
TFESC = 0xDD
SMACK_FLAG = 0x80
RETURN = 0xFF
CRC16_ARC = crcmod.predefined.mkPredefinedCrcFun("crc-16")
#: Largest unescaped frame (command byte + data + CRC) the decoder accepts.
MAX_FRAME = 2048
_FEND, _FESC = bytes([FEND]), bytes([FESC])


class KissCommand(enum.IntEnum):
    """KISS command codes (low nibble of the command byte)."""

    DATA = 0
    TX_DELAY = 1
    PERSISTENCE = 2
    SLOT_TIME = 3
    TX_TAIL = 4
    FULL_DUPLEX = 5
    SET_HARDWARE = 6


@dataclass(frozen=True, slots=True)
class KissFrame:
    """One decoded frame: ``command`` (0..15 or 0xFF Return), ``port``, ``data``,
    ``crc`` whether it carried a (verified) SMACK CRC."""

    command: int
    port: int
    data: bytes
    crc: bool = False


def escape(data: bytes) -> bytes:
    """KISS-escape ``data`` (FEND and FESC transposed)."""
    return (
        bytes(data)
        .replace(bytes([FESC]), bytes([FESC, TFESC]))
        .replace(bytes([FEND]), bytes([FESC, TFEND]))
    )


def unescape(data: bytes) -> bytes:
    """Undo ``escape``. Raises KissError on FESC followed by anything but TFEND/TFESC."""
    data = bytes(data)
    if _FEND in data:
        raise KissError("unescaped FEND inside a frame")
    if _FESC not in data:
        return data
    parts = data.split(_FESC)
    out = [parts[0]]
    for part in parts[1:]:  # each part follows one FESC: it must start with TFEND / TFESC
        nxt = part[0] if part else None  # None: FESC FESC, or FESC at the end
        if nxt == TFEND:
            out.append(_FEND)
        elif nxt == TFESC:
            out.append(_FESC)
        else:
            raise KissError(f"FESC followed by {nxt!r}, expected TFEND or TFESC")
        out.append(part[1:])
    return b"".join(out)


def encode(data: bytes, command: int = KissCommand.DATA, port: int = 0, crc: bool = False) -> bytes:
    """One frame for the wire, both FENDs included."""
    if not 0 <= command <= 15:
        raise KissError(f"command {command} outside 0..15")
    if not 0 <= port <= (7 if crc else 15):
        raise KissError(f"port {port} outside 0..{7 if crc else 15}")
    raw = bytes([(port << 4) | command | (SMACK_FLAG if crc else 0)]) + bytes(data)
    if crc:
        raw += CRC16_ARC(raw).to_bytes(2, "little")
    return bytes([FEND]) + escape(raw) + bytes([FEND])


def decode_body(body: bytes, require_crc: bool = False) -> KissFrame:
    """Decode one frame body (bytes between two FENDs, still escaped)."""
    raw = unescape(body)
    if not raw:
        raise KissError("empty frame (no command byte)")
    cmd = raw[0]
    if cmd == RETURN:
        return KissFrame(RETURN, 0, raw[1:])
    if cmd & SMACK_FLAG:
        if len(raw) < 3:
            raise KissError(f"SMACK frame of {len(raw)} bytes is shorter than 3")
        if CRC16_ARC(raw[:-2]) != int.from_bytes(raw[-2:], "little"):
            raise KissError("SMACK CRC-16 mismatch")
        c = cmd & 0x7F
        return KissFrame(c & 0x0F, c >> 4, raw[1:-2], True)
    if require_crc:
        raise KissError(f"frame without SMACK CRC (command byte 0x{cmd:02x}) on a CRC link")
    return KissFrame(cmd & 0x0F, cmd >> 4, raw[1:], False)


@dataclass(slots=True)
class KissStats:
    """Frames decoded, frames dropped, bytes dropped."""

    frames: int = 0
    errors: int = 0
    garbage_bytes: int = 0


class KissDecoder:
    """Incremental KISS decoder: never raises; bad frames are dropped and counted.

    Bytes before the first FEND are garbage (counted). Empty frames (FEND FEND) are idle
    fill. ``require_crc``: drop frames without a SMACK CRC (counted as errors).
    """

    __slots__ = ("_buf", "_in_frame", "require_crc", "stats")

    def __init__(self, require_crc: bool = False) -> None:
        self.require_crc = require_crc
        self._buf = bytearray()
        self._in_frame = False
        self.stats = KissStats()

    def feed(self, data: bytes) -> list[KissFrame]:
        """Frames completed by ``data``."""
        out: list[KissFrame] = []
        parts = bytes(data).split(_FEND)
        last = len(parts) - 1
        for i, chunk_start in enumerate(parts):
            b = i < last  # this piece ends at a FEND
            if not self._in_frame:
                self.stats.garbage_bytes += len(chunk_start)
                if b:
                    self._in_frame = True
                continue
            self._buf += chunk_start
            if len(self._buf) > 2 * MAX_FRAME:
                self.stats.errors += 1
                self.stats.garbage_bytes += len(self._buf)
                self._buf.clear()
                self._in_frame = False
                continue
            if b:
                body = bytes(self._buf)
                self._buf.clear()
                if not body:
                    continue
                try:
                    out.append(decode_body(body, self.require_crc))
                    self.stats.frames += 1
                except KissError:
                    self.stats.errors += 1
                    self.stats.garbage_bytes += len(body) + 1
        return out
