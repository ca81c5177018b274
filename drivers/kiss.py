"""KISS framing (TNC host protocol), with an optional length-checked CRC-32C.

A KISS frame is ``FEND, command, data…, FEND`` where FEND = 0xC0 and, inside, 0xC0 is
sent as ``FESC TFEND`` (0xDB 0xDC) and 0xDB as ``FESC TFESC`` (0xDB 0xDD). The command
byte holds the port in its high nibble and the command in its low nibble
(0 data, 1 TXDELAY, 2 P, 3 SlotTime, 4 TXtail, 5 FullDuplex, 6 SetHardware; 0xFF Return).

With a CRC the command byte has bit 7 set (the SMACK flag; the port is then limited to
0..7) and the frame is ``command, LEN, data, CRC``: ``LEN`` the data length (2 bytes
big-endian) and ``CRC`` a CRC-32C (crcmod predefined ``"crc-32c"``, check value
0xE3069283) over command byte, ``LEN`` and data, 4 bytes big-endian. SMACK's own trailer
(a bare CRC-16/ARC, initial value 0, no final XOR) accepts any frame followed by two zero
bytes and a truncated frame 1 time in 2^16; with the length inside the checked bytes a
frame that lost or gained bytes never decodes. This is therefore SMACK's flag with a Bolas
trailer, not interoperable with a SMACK TNC; both ends use this module.

A decoder with ``require_crc`` drops every frame without the flag and CRC (Return
included), drops frames whose unescaped size exceeds :data:`MAX_FRAME`, and after a run of
bytes too long for any frame resumes at the next FEND (which opens the next frame).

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
CRC32C = crcmod.predefined.mkPredefinedCrcFun("crc-32c")
#: bytes a CRC frame adds after the command byte: LEN (2) + CRC (4)
CRC_OVERHEAD = 6
#: Largest unescaped frame (command byte + LEN + data + CRC) the decoder accepts.
MAX_FRAME = 2048
#: Longest escaped body that can still hold a legal frame (every byte escaped)
MAX_BODY = 2 * MAX_FRAME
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
    data = bytes(data)
    raw = bytes([(port << 4) | command | (SMACK_FLAG if crc else 0)])
    if crc:
        raw += len(data).to_bytes(2, "big") + data
        raw += CRC32C(raw).to_bytes(4, "big")
    else:
        raw += data
    if len(raw) > MAX_FRAME:
        raise KissError(f"frame of {len(raw)} bytes exceeds MAX_FRAME = {MAX_FRAME}")
    return bytes([FEND]) + escape(raw) + bytes([FEND])


def decode_body(body: bytes, require_crc: bool = False) -> KissFrame:
    """Decode one frame body (bytes between two FENDs, still escaped)."""
    if len(body) > MAX_BODY:
        raise KissError(f"frame body of {len(body)} bytes exceeds {MAX_BODY}")
    raw = unescape(body)
    if not raw:
        raise KissError("empty frame (no command byte)")
    if len(raw) > MAX_FRAME:
        raise KissError(f"frame of {len(raw)} bytes exceeds MAX_FRAME = {MAX_FRAME}")
    cmd = raw[0]
    if cmd == RETURN and not require_crc:
        return KissFrame(RETURN, 0, raw[1:])
    if cmd & SMACK_FLAG:
        if len(raw) < 1 + CRC_OVERHEAD:
            raise KissError(f"CRC frame of {len(raw)} bytes is shorter than {1 + CRC_OVERHEAD}")
        head, crc = raw[:-4], int.from_bytes(raw[-4:], "big")
        if CRC32C(head) != crc:
            raise KissError("frame CRC-32C mismatch")
        length = int.from_bytes(head[1:3], "big")
        if length != len(head) - 3:
            raise KissError(f"length field {length} but {len(head) - 3} data bytes received")
        c = cmd & 0x7F
        return KissFrame(c & 0x0F, c >> 4, head[3:], True)
    if require_crc:
        raise KissError(f"frame without CRC (command byte 0x{cmd:02x}) on a CRC link")
    return KissFrame(cmd & 0x0F, cmd >> 4, raw[1:], False)


@dataclass(slots=True)
class KissStats:
    """Frames decoded, frames dropped (``oversize`` of them for length), bytes dropped."""

    frames: int = 0
    errors: int = 0
    garbage_bytes: int = 0
    oversize: int = 0


class FendSplitter:
    """Cuts a KISS byte stream into frame bodies (the bytes between two FENDs).

    ``feed(data)`` returns the bodies completed by ``data``, with ``None`` for each body
    that grew past ``max_body`` bytes (dropped without buffering it: memory stays bounded,
    and the FEND that ends it still opens the next frame, so a long junk run never costs
    the frame after it). Bytes before the first FEND are counted in ``garbage_bytes``;
    empty bodies (FEND FEND, idle fill) are skipped.
    """

    __slots__ = ("_buf", "_discarding", "_in_frame", "garbage_bytes", "max_body")

    def __init__(self, max_body: int = MAX_BODY) -> None:
        self.max_body = max_body
        self._buf = bytearray()
        self._in_frame = False
        self._discarding = False
        self.garbage_bytes = 0

    def feed(self, data: bytes) -> list[bytes | None]:
        """Bodies completed by ``data`` (``None``: an oversize body, dropped)."""
        out: list[bytes | None] = []
        parts = bytes(data).split(_FEND)
        last = len(parts) - 1
        for i, part in enumerate(parts):
            closed = i < last  # a FEND follows this part
            if not self._in_frame:
                self.garbage_bytes += len(part)
                self._in_frame = closed
                continue
            if self._discarding:
                self.garbage_bytes += len(part)
            else:
                self._buf += part
                if len(self._buf) > self.max_body:
                    self.garbage_bytes += len(self._buf)
                    self._buf.clear()
                    self._discarding = True
                    out.append(None)
            if closed:
                if not self._discarding and self._buf:
                    out.append(bytes(self._buf))
                self._buf.clear()
                self._discarding = False
        return out


class KissDecoder:
    """Incremental KISS decoder: never raises; bad frames are dropped and counted.

    Bytes before the first FEND are garbage (counted). Empty frames (FEND FEND) are idle
    fill. ``require_crc``: drop every frame without the CRC (counted as errors); bodies
    longer than :data:`MAX_BODY` are dropped (``oversize``) without costing the next frame.
    """

    __slots__ = ("_split", "require_crc", "stats")

    def __init__(self, require_crc: bool = False) -> None:
        self.require_crc = require_crc
        self._split = FendSplitter()
        self.stats = KissStats()

    def feed(self, data: bytes) -> list[KissFrame]:
        """Frames completed by ``data``."""
        out: list[KissFrame] = []
        for body in self._split.feed(data):
            if body is None:
                self.stats.errors += 1
                self.stats.oversize += 1
                continue
            try:
                out.append(decode_body(body, self.require_crc))
                self.stats.frames += 1
            except KissError:
                self.stats.errors += 1
                self.stats.garbage_bytes += len(body) + 1
        self.stats.garbage_bytes += self._split.garbage_bytes
        self._split.garbage_bytes = 0
        return out
