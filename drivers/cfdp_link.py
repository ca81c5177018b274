"""CFDP (CCSDS 727.0) PDUs on the UHF link, and the parts both entities share (cfdp-py 0.7.0).

Wire: each CFDP PDU (with its PDU CRC-16) is the user data of one CCSDS space packet without
secondary header on the module's CFDP APID, :func:`cfdp_apid` (``CFDP_APID_BASE + module``);
packet type TM from module to ground (Metadata, File Data, EOF, ACK of Finished), TC from
ground to module (ACK of EOF, NAK, Finished). The packet goes in one KISS frame with the
SMACK CRC-16 (``drivers.ccsds.framing``), as every other packet on the link. CFDP packets
carry no SDLS tag: a replayed or forged NAK or ACK can only make the module resend data or
stop resending it, and the file's CRC-32 in the EOF PDU still decides whether the ground
keeps it.

Entity ids (1 byte): module ``m`` is ``m``, the ground is :data:`GROUND_ENTITY`.

Time: cfdp-py's timers (``spacepackets.countdown.Countdown``) read ``time.time()``. Here
they read the time the caller passes to each entity step (:func:`entity_time`), so a
transfer runs in simulated seconds in the SITL and tests, reproducibly, and in wall
seconds on board. Outside a step they read wall time, as before.
"""

from __future__ import annotations

import contextlib
import contextvars
import logging
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

from cfdppy.filestore import VirtualFilestore
from cfdppy.mib import (
    CheckTimerProvider,
    DefaultFaultHandlerBase,
    EntityType,
    RemoteEntityConfig,
)
from cfdppy.user import (
    CfdpUserBase,
    FileSegmentRecvdParams,
    MetadataRecvParams,
    TransactionFinishedParams,
    TransactionParams,
)
from spacepackets import countdown
from spacepackets.ccsds.spacepacket import (
    PacketType,
    SequenceFlags,
    SpacePacket,
    SpacePacketHeader,
)
from spacepackets.cfdp import (
    ChecksumType,
    ConditionCode,
    CrcFlag,
    TransactionId,
    TransmissionMode,
)
from spacepackets.cfdp.pdu import PduFactory
from spacepackets.cfdp.pdu.helper import GenericPduPacket
from spacepackets.util import ByteFieldU8, UnsignedByteField

from drivers.ccsds.framing import KissDeframer, encode_frame

log = logging.getLogger(__name__)

CFDP_APID_BASE = 0x400
GROUND_ENTITY = 0x7F
#: largest PDU, bytes (a KISS frame of the radio takes 1024 with room for the headers)
MAX_PDU_LEN = 256
#: file data per File Data PDU, bytes
SEGMENT_LEN = 200
#: cfdp-py timers count in ms from this offset, so a simulated t_s = 0 is not epoch 0
_EPOCH_MS = 1_000_000_000_000

_now_ms: contextvars.ContextVar[int | None] = contextvars.ContextVar("cfdp_now_ms", default=None)
_wall_ms = countdown.time_ms


def _time_ms() -> int:
    now = _now_ms.get()
    return _wall_ms() if now is None else now


countdown.time_ms = _time_ms


@contextlib.contextmanager
def entity_time(t_s: float) -> Iterator[None]:
    """cfdp-py timers read ``t_s`` (seconds) inside this block."""
    token = _now_ms.set(_EPOCH_MS + round(t_s * 1000.0))
    try:
        yield
    finally:
        _now_ms.reset(token)


def cfdp_apid(module: int) -> int:
    """CFDP APID of module ``module`` (1..1022)."""
    if isinstance(module, bool) or not isinstance(module, int) or not 1 <= module <= 1022:
        raise ValueError(f"module={module!r} is not a module number 1..1022")
    return CFDP_APID_BASE + module


def entity_id(n: int) -> UnsignedByteField:
    """The 1-byte CFDP entity id ``n``."""
    return ByteFieldU8(n)


def remote_config(
    entity: int, ack_interval_s: float = 5.0, limit: int = 10_000
) -> RemoteEntityConfig:
    """Class 2 toward ``entity``: CRC-32 file checksum, PDU CRC, closure, immediate NAKs.

    ``ack_interval_s``: positive-ACK and NAK timer; ``limit``: expirations before a fault
    — large, so a transfer outlives an outage of ``limit * ack_interval_s`` and resumes.
    """
    return RemoteEntityConfig(
        entity_id=entity_id(entity),
        max_file_segment_len=SEGMENT_LEN,
        max_packet_len=MAX_PDU_LEN,
        closure_requested=True,
        crc_on_transmission=True,
        default_transmission_mode=TransmissionMode.ACKNOWLEDGED,
        crc_type=ChecksumType.CRC_32,
        positive_ack_timer_interval_seconds=ack_interval_s,
        positive_ack_timer_expiration_limit=limit,
        check_limit=limit,
        immediate_nak_mode=True,
        nak_timer_interval_seconds=ack_interval_s,
        nak_timer_expiration_limit=limit,
    )


class CheckTimers(CheckTimerProvider):
    """Check timers of ``interval_s`` (class 1 only; class 2 uses NAKs)."""

    def __init__(self, interval_s: float = 5.0) -> None:
        self.interval_s = interval_s

    def provide_check_timer(
        self,
        local_entity_id: UnsignedByteField,
        remote_entity_id: UnsignedByteField,
        entity_type: EntityType,
    ) -> countdown.Countdown:
        return countdown.Countdown.from_seconds(self.interval_s)


@dataclass
class FaultLog(DefaultFaultHandlerBase):
    """Records every CFDP fault (condition code and progress) and logs it."""

    faults: list[tuple[str, int]] = field(default_factory=list)

    def __post_init__(self) -> None:
        super().__init__()

    def _record(self, what: str, cond: ConditionCode, progress: int) -> None:
        self.faults.append((cond.name, progress))
        log.warning("CFDP %s: %s at %d bytes", what, cond.name, progress)

    def notice_of_suspension_cb(
        self, transaction_id: TransactionId, cond: ConditionCode, progress: int
    ) -> None:
        self._record("suspension", cond, progress)

    def notice_of_cancellation_cb(
        self, transaction_id: TransactionId, cond: ConditionCode, progress: int
    ) -> None:
        self._record("cancellation", cond, progress)

    def abandoned_cb(
        self, transaction_id: TransactionId, cond: ConditionCode, progress: int
    ) -> None:
        self._record("abandoned", cond, progress)

    def ignore_cb(self, transaction_id: TransactionId, cond: ConditionCode, progress: int) -> None:
        self._record("ignored", cond, progress)


def wrap_pdu(pdu: bytes, module: int, seq_count: int, downlink: bool) -> bytes:
    """One KISS frame carrying ``pdu`` in a space packet on ``cfdp_apid(module)``."""
    if not pdu:
        raise ValueError("PDU is empty")
    header = SpacePacketHeader(
        packet_type=PacketType.TM if downlink else PacketType.TC,
        apid=cfdp_apid(module),
        seq_count=seq_count % 16384,
        data_len=len(pdu) - 1,
        sec_header_flag=False,
        seq_flags=SequenceFlags.UNSEGMENTED,
    )
    return encode_frame(bytes(SpacePacket(header, None, bytes(pdu)).pack()))


@dataclass
class PduReader:
    """Frames → CFDP PDUs of one module's CFDP APID and one direction.

    Anything else (broken frame, other APID or type, bad length, PDU that does not parse or
    fails its CRC) is dropped and counted by reason in ``rejected``; nothing raises.
    """

    module: int
    downlink: bool
    rejected: dict[str, int] = field(default_factory=dict)
    _deframer: KissDeframer = field(default_factory=KissDeframer)

    def _reject(self, reason: str) -> None:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1

    def feed(self, data: bytes) -> list[GenericPduPacket]:
        """The PDUs in ``data`` (bytes as received, any chunking)."""
        out = []
        for item in self._deframer.feed(bytes(data)):
            if not isinstance(item, bytes | bytearray):
                self._reject("frame")
                continue
            pdu = self._packet(bytes(item))
            if pdu is not None:
                out.append(pdu)
        return out

    def _packet(self, packet: bytes) -> GenericPduPacket | None:
        try:
            header = SpacePacketHeader.unpack(packet)
        except ValueError:
            self._reject("packet_header")
            return None
        want = PacketType.TM if self.downlink else PacketType.TC
        if header.apid != cfdp_apid(self.module) or header.packet_type != want:
            self._reject("not_cfdp")
            return None
        if header.packet_len != len(packet) or header.sec_header_flag:
            self._reject("packet_length")
            return None
        return self.parse_pdu(packet[6:])

    def parse_pdu(self, raw: bytes) -> GenericPduPacket | None:
        """Parse one PDU; None (counted) when it does not parse or its CRC fails."""
        try:
            pdu = PduFactory.from_raw(raw)
        except Exception as error:  # hostile bytes: spacepackets raises many kinds
            self._reject(f"pdu:{type(error).__name__}")
            return None
        if pdu is None:
            self._reject("pdu:unknown")
            return None
        if pdu.pdu_header.crc_flag == CrcFlag.NO_CRC:
            self._reject("pdu:no_crc")
            return None
        if pdu.packet_len != len(raw):  # the parser reads its own length, ignores a tail
            self._reject("pdu:length")
            return None
        return pdu


class Indications(CfdpUserBase):
    """The CFDP user: records the indications an entity raises (``finished`` last)."""

    def __init__(self, vfs: VirtualFilestore | None = None) -> None:
        super().__init__(vfs)
        self.finished: TransactionFinishedParams | None = None
        self.eof_sent = 0
        self.eof_received = 0
        self.segments_received = 0
        self.faults: list[str] = []

    def transaction_indication(self, transaction_indication_params: TransactionParams) -> None:
        self.finished = None

    def eof_sent_indication(self, transaction_id: TransactionId) -> None:
        self.eof_sent += 1

    def transaction_finished_indication(self, params: TransactionFinishedParams) -> None:
        self.finished = params

    def metadata_recv_indication(self, params: MetadataRecvParams) -> None:
        self.finished = None

    def file_segment_recv_indication(self, params: FileSegmentRecvdParams) -> None:
        self.segments_received += 1

    def report_indication(self, transaction_id: TransactionId, status_report: Any) -> None:
        pass

    def suspended_indication(self, transaction_id: TransactionId, cond_code: ConditionCode) -> None:
        self.faults.append(f"suspended:{cond_code.name}")

    def resumed_indication(self, transaction_id: TransactionId, progress: int) -> None:
        pass

    def fault_indication(
        self, transaction_id: TransactionId, cond_code: ConditionCode, progress: int
    ) -> None:
        self.faults.append(f"fault:{cond_code.name}@{progress}")

    def abandoned_indication(
        self, transaction_id: TransactionId, cond_code: ConditionCode, progress: int
    ) -> None:
        self.faults.append(f"abandoned:{cond_code.name}@{progress}")

    def eof_recv_indication(self, transaction_id: TransactionId) -> None:
        self.eof_received += 1


def pack_reply(pdu: Any) -> bytes | None:
    """``pdu.pack()``, or None when a field copied from a hostile PDU (e.g. an EOF's
    condition code) does not fit its wire field: that reply is not sent."""
    try:
        return bytes(pdu.pack())
    except (ValueError, OverflowError, struct.error) as error:
        log.warning("CFDP reply %s not packed: %s", type(pdu).__name__, error)
        return None
