"""Mission time on the wire as a CCSDS CDS short time code (CCSDS 301.0-B, 7 bytes).

Simulated and flight time inside Bolas is ``t_s``, seconds since the mission epoch
(scene start in SITL). On the wire it is a CDS short code: P-field ``0x40``, 16-bit day
count since 1958-01-01 and 32-bit milliseconds of day. The mission epoch is
:data:`MISSION_EPOCH` (UTC), so ``t_s = 0`` is that instant; resolution is 1 ms, and
times before the epoch or beyond the 16-bit day range are rejected.
"""

from __future__ import annotations

import datetime as dt
import math

from spacepackets.ccsds.time import CdsShortTimestamp

from drivers.ccsds.errors import DecodeError, DecodeReason

CCSDS_EPOCH = dt.date(1958, 1, 1)
#: t_s = 0 on the wire (UTC midnight); configurable only by changing both ends together
MISSION_EPOCH = dt.date(2030, 1, 1)
EPOCH_DAYS = (MISSION_EPOCH - CCSDS_EPOCH).days
MS_PER_DAY = 86_400_000
TIMECODE_LEN = CdsShortTimestamp.TIMESTAMP_SIZE
#: largest t_s the 16-bit day field can carry after the mission epoch
MAX_T_S = ((0xFFFF - EPOCH_DAYS + 1) * MS_PER_DAY - 1) / 1000.0


def cds_fields(t_s: float) -> tuple[int, int]:
    """``(CCSDS day, ms of day)`` of ``t_s`` (s since the mission epoch, >= 0), rounded to
    1 ms; ValueError outside the CDS range. What :func:`encode_time` packs."""
    if not math.isfinite(t_s) or t_s < 0 or t_s > MAX_T_S:
        raise ValueError(f"t_s={t_s!r} s is outside the CDS range [0, {MAX_T_S}] s")
    days, ms = divmod(round(t_s * 1000.0), MS_PER_DAY)
    return EPOCH_DAYS + days, ms


def encode_time(t_s: float) -> bytes:
    """``t_s`` (s since the mission epoch, >= 0) as 7 CDS short bytes, rounded to 1 ms."""
    days, ms = cds_fields(t_s)
    stamp = CdsShortTimestamp(days, ms, init_dt_unix_stamp=False)
    return stamp.pack()


def decode_time(data: bytes) -> float:
    """7 CDS short bytes back to ``t_s``; :class:`DecodeError` (BAD_TIMECODE) if invalid."""
    try:
        days, ms = CdsShortTimestamp.unpack_from_raw(data[:TIMECODE_LEN])
    except ValueError as error:  # BytesTooShortError is a ValueError
        raise DecodeError(DecodeReason.BAD_TIMECODE, str(error)) from None
    if data[0] != 0x40:
        raise DecodeError(DecodeReason.BAD_TIMECODE, f"P-field {data[0]:#04x}, expected 0x40")
    if ms >= MS_PER_DAY:
        raise DecodeError(DecodeReason.BAD_TIMECODE, f"ms of day {ms} >= {MS_PER_DAY}")
    if days < EPOCH_DAYS:
        raise DecodeError(DecodeReason.BAD_TIMECODE, f"day {days} is before the mission epoch")
    return ((days - EPOCH_DAYS) * MS_PER_DAY + ms) / 1000.0
