"""The packet layer of the UHF link, shared by the flight side and the ground.

CCSDS Space Packets with ECSS PUS-C secondary headers (built and parsed with
``spacepackets`` 0.32.0), SDLS-style authentication of telecommands, PUS service
payloads, CDS time codes and KISS framing with the CRC-32C of ``drivers.kiss``. Imports only
``hal`` and external libraries, so both the flight software and the ground use it.

Modules: :mod:`.packets` (TC/TM layout), :mod:`.pus` (services 1, 3, 5, 8, 11, 17),
:mod:`.auth` (tags, anti-replay, :class:`TelecommandAcceptor`), :mod:`.keys` (key files
and environment), :mod:`.framing` (KISS), :mod:`.values` (typed values),
:mod:`.timecode` (CDS short), :mod:`.errors` (typed decode errors and counters),
:mod:`.source` (the flight side's TM packetizer, :class:`TelemetrySource`),
:mod:`.schedule` (the on-board PUS-11 schedule, :class:`TimeBasedSchedule`).
"""

from drivers.ccsds.auth import (
    Accepted,
    Rejected,
    RejectReason,
    ReplayWindow,
    TelecommandAcceptor,
    compute_tag,
)
from drivers.ccsds.errors import DecodeCounters, DecodeError, DecodeReason
from drivers.ccsds.framing import KissDeframer, decode_frame, encode_frame
from drivers.ccsds.packets import (
    TAG_LEN,
    TcPacket,
    TmPacket,
    build_plain_tc,
    build_tc,
    build_tm,
    module_apid,
    parse_tc,
    parse_tm,
)
from drivers.ccsds.schedule import TimeBasedSchedule
from drivers.ccsds.source import TelemetrySource

__all__ = [
    "TAG_LEN",
    "Accepted",
    "DecodeCounters",
    "DecodeError",
    "DecodeReason",
    "KissDeframer",
    "RejectReason",
    "Rejected",
    "ReplayWindow",
    "TcPacket",
    "TelecommandAcceptor",
    "TelemetrySource",
    "TimeBasedSchedule",
    "TmPacket",
    "build_plain_tc",
    "build_tc",
    "build_tm",
    "compute_tag",
    "decode_frame",
    "encode_frame",
    "module_apid",
    "parse_tc",
    "parse_tm",
]
