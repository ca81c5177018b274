"""Typed decode errors and counters for everything that comes off the UHF link.

A decoder in this package never raises anything but :class:`DecodeError` for bad input,
and every :class:`DecodeError` carries a :class:`DecodeReason`, so a receiver can count
and drop a corrupt frame without a traceback (DESIGN.md, "Errors").
"""

from __future__ import annotations

import enum
from collections import Counter


class DecodeReason(enum.Enum):
    """Why bytes from the link could not be turned into a packet."""

    TRUNCATED = "truncated"  #: fewer bytes than a header or a length field announces
    TRAILING_BYTES = "trailing_bytes"  #: more bytes than the packet length field announces
    BAD_FRAME = "bad_frame"  #: KISS framing broken (bad escape, bad command byte, empty)
    BAD_FRAME_CRC = "bad_frame_crc"  #: link-layer frame check (KISS CRC-32C + length) failed
    BAD_PACKET_CRC = "bad_packet_crc"  #: PUS packet error control (CRC-16/CCITT-FALSE) failed
    BAD_HEADER = "bad_header"  #: CCSDS primary header fields not what this mission uses
    BAD_SECONDARY_HEADER = "bad_secondary_header"  #: PUS-C secondary header invalid
    BAD_TIMECODE = "bad_timecode"  #: CDS short time code invalid
    BAD_PAYLOAD = "bad_payload"  #: service payload does not parse for its (service, subtype)
    BAD_VALUE = "bad_value"  #: a typed value (telemetry sample, argument) is invalid
    UNKNOWN_SERVICE = "unknown_service"  #: (service, subtype) not one this mission speaks


class DecodeError(ValueError):
    """Bad bytes from the link: ``reason`` says which check failed, ``detail`` says how."""

    def __init__(self, reason: DecodeReason, detail: str, raw: bytes = b"") -> None:
        super().__init__(f"{reason.value}: {detail}")
        self.reason = reason
        self.detail = detail
        self.raw = raw  #: the offending bytes where the decoder has them (for archiving)


class DecodeCounters:
    """Counts of decode failures by reason, plus successes (plain ints, cheap to read)."""

    def __init__(self) -> None:
        self.ok = 0
        self.errors: Counter[DecodeReason] = Counter()

    def count(self, error: DecodeError) -> None:
        """Record one failure."""
        self.errors[error.reason] += 1

    @property
    def total_errors(self) -> int:
        return sum(self.errors.values())

    def as_dict(self) -> dict[str, int]:
        """JSON-able snapshot: ``{"ok": n, "<reason>": n, ...}``."""
        return {"ok": self.ok, **{r.value: n for r, n in sorted(self.errors.items(), key=str)}}
