"""KISS framing with a CRC for CCSDS packets over the UHF radio — via ``drivers.kiss``.

One CCSDS packet per KISS data frame, with the SMACK CRC-16 (CRC-16/ARC over command byte
and data, low byte first), exactly as the UHF radio driver (``drivers.devices.radio``)
writes and reads them: ``drivers/kiss.py`` is the one definition of this wire format;
this module only adapts it to the packet layer's typed errors and counters.

:class:`KissDeframer` reads a byte stream in chunks of any size and yields each frame's
packet, or a :class:`~drivers.ccsds.errors.DecodeError` for a broken frame (bad escape,
bad or missing CRC, not a data frame on port 0..7), and counts both.
"""

from __future__ import annotations

from collections.abc import Iterator

from drivers import kiss
from drivers.ccsds.errors import DecodeCounters, DecodeError, DecodeReason
from drivers.errors import KissError

FEND = kiss.FEND
FESC = kiss.FESC
TFEND = kiss.TFEND
TFESC = kiss.TFESC
FCS_LEN = 2
#: longest escaped frame body the deframer buffers before dropping it (bytes)
MAX_FRAME_LEN = 2 * kiss.MAX_FRAME


def fcs(data: bytes) -> bytes:
    """The SMACK CRC-16/ARC of ``data`` (command byte + packet), low byte first."""
    return kiss.CRC16_ARC(bytes(data)).to_bytes(2, "little")


def encode_frame(packet: bytes, port: int = 0) -> bytes:
    """One KISS data frame with SMACK CRC carrying ``packet`` (``port`` 0..7)."""
    if not packet:
        raise ValueError("packet is empty")
    try:
        return kiss.encode(bytes(packet), kiss.KissCommand.DATA, port=port, crc=True)
    except KissError as error:
        raise ValueError(str(error)) from None


def decode_frame_body(body: bytes) -> tuple[int, bytes]:
    """(port, packet) from the bytes between two FENDs; DecodeError if broken."""
    try:
        frame = kiss.decode_body(bytes(body), require_crc=True)
    except KissError as error:
        text = str(error)
        reason = DecodeReason.BAD_FRAME_CRC if "mismatch" in text else DecodeReason.BAD_FRAME
        if "shorter" in text or "empty" in text:
            reason = DecodeReason.TRUNCATED
        raise DecodeError(reason, text, bytes(body)) from None
    if frame.command != kiss.KissCommand.DATA:
        raise DecodeError(DecodeReason.BAD_FRAME, f"KISS command {frame.command} is not data")
    if not frame.data:
        raise DecodeError(DecodeReason.TRUNCATED, "data frame without a packet", bytes(body))
    return frame.port, frame.data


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
    are idle fill, not frames. A frame body longer than :data:`MAX_FRAME_LEN` is dropped
    as BAD_FRAME.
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
                if len(self._buf) > MAX_FRAME_LEN:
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
