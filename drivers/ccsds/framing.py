"""KISS framing with a CRC for packets over the UHF radio.

One CCSDS packet per KISS frame (KA9Q/K3MC KISS, TAPR): ``FEND, command byte, escaped
(command byte + packet + FCS), FEND``. The command byte is ``port << 4 | 0`` (data
frame); it is escaped like the rest, so port 12 (0xC0) cannot end the frame early. The FCS is
CRC-16/X.25 (the AX.25 frame check sequence, via ``crcmod``), sent low byte first as
AX.25 does, over the packet bytes. KISS escapes ``FEND`` (0xC0) as ``FESC TFEND`` and
``FESC`` (0xDB) as ``FESC TFESC``.

The packet layer keeps its own framing here because ``drivers/kiss.py`` had not landed
when it was written; the two should merge into one definition of the wire format.

:class:`KissDeframer` reads a byte stream in chunks of any size and yields each frame's
packet, or a :class:`~drivers.ccsds.errors.DecodeError` for a broken frame, and counts.
"""

from __future__ import annotations

from collections.abc import Iterator

import crcmod.predefined

from drivers.ccsds.errors import DecodeCounters, DecodeError, DecodeReason

FEND = 0xC0
FESC = 0xDB
TFEND = 0xDC
TFESC = 0xDD
FCS_LEN = 2
#: longest packet accepted in one frame (bytes); a CCSDS packet is at most 65542
MAX_PACKET_LEN = 65542 + FCS_LEN

_crc_x25 = crcmod.predefined.mkPredefinedCrcFun("x-25")


def fcs(data: bytes) -> bytes:
    """CRC-16/X.25 of ``data``, low byte first (AX.25 order)."""
    return _crc_x25(bytes(data)).to_bytes(2, "little")


def _escape(data: bytes) -> bytes:
    return (
        bytes(data)
        .replace(bytes((FESC,)), bytes((FESC, TFESC)))
        .replace(bytes((FEND,)), bytes((FESC, TFEND)))
    )


def encode_frame(packet: bytes, port: int = 0) -> bytes:
    """One KISS data frame carrying ``packet`` and its FCS."""
    if not 0 <= port <= 15:
        raise ValueError(f"port={port} is not a KISS port 0..15")
    if not packet:
        raise ValueError("packet is empty")
    body = bytes((port << 4,)) + bytes(packet) + fcs(packet)
    return bytes((FEND,)) + _escape(body) + bytes((FEND,))


def decode_frame_body(body: bytes) -> tuple[int, bytes]:
    """(port, packet) from the bytes between two FENDs; DecodeError if broken."""
    if len(body) < 1:
        raise DecodeError(DecodeReason.BAD_FRAME, "empty frame")
    if FESC in body:
        pieces = body.split(bytes((FESC,)))
        out = bytearray(pieces[0])
        for piece in pieces[1:]:
            if not piece:
                raise DecodeError(DecodeReason.BAD_FRAME, "FESC at end of frame or doubled")
            if piece[0] == TFEND:
                out.append(FEND)
            elif piece[0] == TFESC:
                out.append(FESC)
            else:
                raise DecodeError(DecodeReason.BAD_FRAME, f"FESC followed by {piece[0]:#04x}")
            out += piece[1:]
    else:
        out = bytearray(body)
    command = out[0]
    if command & 0x0F != 0:
        raise DecodeError(DecodeReason.BAD_FRAME, f"command byte {command:#04x} is not data")
    if len(out) <= 1 + FCS_LEN:
        raise DecodeError(DecodeReason.TRUNCATED, f"frame of {len(out)} B has no packet")
    packet, check = bytes(out[1:-FCS_LEN]), bytes(out[-FCS_LEN:])
    if fcs(packet) != check:
        raise DecodeError(DecodeReason.BAD_FRAME_CRC, "CRC-16/X.25 mismatch")
    return command >> 4, packet


def decode_frame(frame: bytes) -> tuple[int, bytes]:
    """(port, packet) from exactly one whole frame ``FEND ... FEND``."""
    if len(frame) < 2 or frame[0] != FEND or frame[-1] != FEND:
        raise DecodeError(DecodeReason.BAD_FRAME, "frame does not start and end with FEND")
    inner = frame[1:-1]
    if FEND in inner:
        raise DecodeError(DecodeReason.BAD_FRAME, "FEND inside frame")
    return decode_frame_body(inner)


class KissDeframer:
    """Stream deframer: ``feed(chunk)`` yields packets or DecodeErrors, counting both.

    Bytes before the first FEND are discarded (resynchronisation); back-to-back FENDs
    are idle fill, not frames. A frame longer than :data:`MAX_PACKET_LEN` escaped bytes
    is dropped as BAD_FRAME.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self._in_frame = False
        self.counters = DecodeCounters()

    def feed(self, chunk: bytes) -> Iterator[bytes | DecodeError]:
        parts = bytes(chunk).split(bytes((FEND,)))
        for i, part in enumerate(parts):
            closed = i < len(parts) - 1  # a FEND follows this part
            if self._in_frame:
                self._buf += part
                if len(self._buf) > 2 * MAX_PACKET_LEN:
                    error = DecodeError(
                        DecodeReason.BAD_FRAME, "frame longer than the maximum", bytes(self._buf)
                    )
                    self._buf.clear()
                    self._in_frame = False
                    self.counters.count(error)
                    yield error
                    if closed:
                        self._in_frame = True
                    continue
            if not closed:
                continue
            if self._in_frame and self._buf:
                body = bytes(self._buf)
                self._buf.clear()
                try:
                    _, packet = decode_frame_body(body)
                except DecodeError as error:
                    error.raw = body
                    self.counters.count(error)
                    yield error
                else:
                    self.counters.ok += 1
                    yield packet
            self._in_frame = True
