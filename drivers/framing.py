"""Serial framing: COBS byte stuffing, a length field, a CRC-32C and a 0x00 delimiter.

On the wire one frame is ``0x00 || COBS(LEN || payload || CRC) || 0x00``:

- ``LEN``: the payload length, 2 bytes big-endian;
- ``CRC``: CRC-32C over ``LEN || payload`` (crcmod predefined ``"crc-32c"``: Castagnoli
  polynomial 0x1EDC6F41 reflected, initial value and final XOR 0xFFFFFFFF; check value
  0xE3069283 for ``b"123456789"``), appended big-endian. The length is protected by the
  CRC and checked against the bytes received, so a frame that lost or gained bytes (a
  flipped delimiter merging it with noise, a lost tail) never decodes: a CRC alone accepts
  ``M || CRC(M) || k`` for a fixed ``k`` (its residue), the length check does not;
- COBS (the ``cobs`` package) removes every 0x00 from the stuffed bytes, so 0x00 only
  ever appears as the frame delimiter and a receiver resynchronises on the next one;
- the leading 0x00 ends whatever line noise came before, so the frame after a burst of
  garbage still decodes (empty frames between two delimiters are ignored).

``StreamDecoder`` turns an arbitrary byte stream (partial frames across reads, garbage,
corruption) into payloads; it never raises, it drops and counts.
"""

from __future__ import annotations

from dataclasses import dataclass

import crcmod.predefined
from cobs import cobs

from drivers.errors import CrcError, FrameError

#: Largest payload (bytes, CRC excluded) a frame may carry.
MAX_PAYLOAD = 1024
DELIMITER = b"\x00"
CRC32C = crcmod.predefined.mkPredefinedCrcFun("crc-32c")
#: bytes a frame adds around its payload before stuffing: length (2) + CRC (4)
OVERHEAD = 6


def max_encoded_length(max_payload: int = MAX_PAYLOAD) -> int:
    """Longest COBS body (delimiter excluded) of a frame with ``max_payload`` bytes."""
    raw = max_payload + OVERHEAD
    return raw + raw // 254 + 1


def encode_frame(payload: bytes, max_payload: int = MAX_PAYLOAD) -> bytes:
    """``payload`` (0..``max_payload`` bytes) framed for the wire (both delimiters)."""
    if not 0 <= len(payload) <= max_payload:
        raise FrameError(f"payload length {len(payload)} outside 0..{max_payload} bytes")
    head = len(payload).to_bytes(2, "big") + bytes(payload)
    return DELIMITER + cobs.encode(head + CRC32C(head).to_bytes(4, "big")) + DELIMITER


def decode_frame(body: bytes, max_payload: int = MAX_PAYLOAD) -> bytes:
    """The payload of one frame body (delimiter removed). Raises FrameError / CrcError."""
    if len(body) > max_encoded_length(max_payload):
        raise FrameError(f"frame body of {len(body)} bytes exceeds the maximum")
    try:
        raw = cobs.decode(bytes(body))
    except cobs.DecodeError as error:
        raise FrameError(f"COBS decode failed: {error}") from None
    if len(raw) < OVERHEAD:
        raise FrameError(f"frame of {len(raw)} bytes is shorter than length + CRC ({OVERHEAD})")
    head, crc = raw[:-4], int.from_bytes(raw[-4:], "big")
    if CRC32C(head) != crc:
        raise CrcError(f"CRC-32C mismatch: frame says 0x{crc:08x}, data gives 0x{CRC32C(head):08x}")
    length = int.from_bytes(head[:2], "big")
    if length != len(head) - 2 or length > max_payload:
        raise FrameError(f"length field {length} but {len(head) - 2} payload bytes received")
    return head[2:]


@dataclass(slots=True)
class DecoderStats:
    """What a stream decoder has seen: good frames, dropped frames by cause, bytes dropped."""

    frames: int = 0
    crc_errors: int = 0
    framing_errors: int = 0
    oversize: int = 0
    garbage_bytes: int = 0

    @property
    def dropped(self) -> int:
        """Frames dropped for any reason."""
        return self.crc_errors + self.framing_errors + self.oversize


class StreamDecoder:
    """Incremental decoder: feed any chunks of bytes, get back the good payloads.

    Bytes up to each 0x00 are one candidate frame; a candidate that fails COBS, length or
    CRC is dropped (counted in ``stats``, its bytes in ``garbage_bytes``) and decoding
    resumes after the delimiter. A run without a delimiter longer than the largest legal
    frame is discarded (``oversize``) until the next delimiter, so memory stays bounded.
    """

    __slots__ = ("_buf", "_discarding", "_limit", "max_payload", "stats")

    def __init__(self, max_payload: int = MAX_PAYLOAD) -> None:
        self.max_payload = max_payload
        self._limit = max_encoded_length(max_payload)
        self._buf = bytearray()
        self._discarding = False
        self.stats = DecoderStats()

    def feed(self, data: bytes) -> list[bytes]:
        """Payloads completed by ``data``, in order."""
        out: list[bytes] = []
        buf = self._buf
        if 0 in data:
            # every candidate completed by ``data`` at once: split at the delimiters
            bodies = (bytes(buf) + bytes(data)).split(DELIMITER)
            buf[:] = bodies.pop()  # the unfinished tail
        else:
            bodies = []
            buf += data
        for body in bodies:
            if self._discarding:
                self._discarding = False
                self.stats.garbage_bytes += len(body) + 1
                continue
            if not body:
                continue  # idle delimiter between frames
            try:
                out.append(decode_frame(body, self.max_payload))
                self.stats.frames += 1
            except CrcError:
                self.stats.crc_errors += 1
                self.stats.garbage_bytes += len(body) + 1
            except FrameError:
                self.stats.framing_errors += 1
                self.stats.garbage_bytes += len(body) + 1
        if len(buf) > self._limit:
            if not self._discarding:
                self.stats.oversize += 1
            self.stats.garbage_bytes += len(buf)
            buf.clear()
            self._discarding = True
        return out

    def reset(self) -> None:
        """Forget any partial frame (counters are kept)."""
        self._buf.clear()
        self._discarding = False
