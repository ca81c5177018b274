"""Faults, link health and command results: how every driver reports trouble upward.

A driver never lets a bus problem escape as an exception storm: a failed exchange gives a
reading with ``valid=False`` and a ``Fault``, or a ``CommandResult`` with ``ok=False``, and
the counters in ``DeviceHealth`` say what happened on the wire.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


class Fault(enum.Enum):
    """Why a reading is invalid or a command failed."""

    NONE = "none"
    TIMEOUT = "timeout"  # no matching reply after all retries
    CORRUPT = "corrupt"  # only corrupt / undecodable replies after all retries
    OUT_OF_RANGE = "out_of_range"  # reply decoded, but a value is outside its valid range
    DEVICE_ERROR = "device_error"  # the device answered and reported an error / NACK
    NOT_RESPONDING = "not_responding"  # link declared dead (consecutive failures)
    TRANSPORT = "transport"  # the port itself failed (closed, OS error)
    INCOMPLETE = "incomplete"  # multi-frame transfer missing chunks or whole-transfer CRC bad
    REJECTED = "rejected"  # command refused before sending (argument outside limits)


class LinkState(enum.Enum):
    """Health of the link to one device."""

    OK = "ok"  # last exchange succeeded
    DEGRADED = "degraded"  # recent failures, below the not-responding threshold
    NOT_RESPONDING = "not_responding"  # consecutive failures reached the threshold


@dataclass(slots=True)
class DeviceHealth:
    """Counters and state of one driver's link. Mutated only by its driver."""

    state: LinkState = LinkState.OK
    last_fault: Fault = Fault.NONE
    requests: int = 0  # request frames sent (retries included)
    replies: int = 0  # matching, well-formed replies received
    timeouts: int = 0  # attempts that got no matching reply
    retries: int = 0  # attempts beyond the first
    corrupt_frames: int = 0  # frames dropped for CRC / framing / decode errors
    garbage_bytes: int = 0  # bytes dropped while resynchronising (serial)
    stale_replies: int = 0  # well-formed replies to an earlier request (dropped)
    out_of_range: int = 0  # replies with at least one value outside its range
    device_errors: int = 0  # NACKs / error status reported by the device
    consecutive_failures: int = 0
    last_reply_t_s: float = float("nan")


@dataclass(frozen=True, slots=True)
class CommandResult:
    """Outcome of a command: ``ok`` and, when not ok, the ``fault`` and a ``detail``."""

    ok: bool
    t_s: float
    fault: Fault = Fault.NONE
    detail: str = ""
