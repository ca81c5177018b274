"""KISS framing with a CRC for CCSDS packets over the UHF radio — via ``drivers.kiss``.

One CCSDS packet per KISS data frame, with the length-checked CRC-32C of ``drivers.kiss``
(command byte with the SMACK flag, data length, data, CRC-32C), exactly as the UHF radio
driver (``drivers.devices.radio``) writes and reads them: ``drivers/kiss.py`` is the one
definition of this wire format; this module only adapts it to the packet layer's typed
errors and counters.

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
#: longest escaped frame body the deframer buffers before dropping it (bytes)
MAX_FRAME_LEN = kiss.MAX_BODY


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
    as BAD_FRAME and the FEND that ends it opens the next frame
    (:class:`drivers.kiss.FendSplitter`, shared with the radio driver's decoder).
    """

    def __init__(self) -> None:
        self._split = kiss.FendSplitter(MAX_FRAME_LEN)
        self.counters = DecodeCounters()

    def feed(self, chunk: bytes) -> Iterator[bytes | DecodeError]:
        for body in self._split.feed(chunk):
            if body is None:
                error = DecodeError(DecodeReason.BAD_FRAME, "frame longer than the maximum")
                self.counters.count(error)
                yield error
                continue
            try:
                _, packet = decode_frame_body(body)
            except DecodeError as error:
                error.raw = body
                self.counters.count(error)
                yield error
            else:
                self.counters.ok += 1
                yield packet
