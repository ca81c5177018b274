"""The module's CFDP source entity: sends one file to the ground, class 2 (acknowledged).

:class:`FileSender` wraps cfdp-py's ``SourceHandler`` (wire and timers in
:mod:`drivers.cfdp_link`). The caller moves bytes: ``step(t_s)`` returns the next frames to
transmit and should be called when the downlink transmitter is free (flow control: one
File Data PDU per step); ``receive(data, t_s)`` takes uplink bytes (ACK, NAK, Finished).
Lost File Data is resent from the ground's NAKs, a lost EOF on the positive-ACK timer, so
after an outage the transfer goes on from where it was: only the segments the ground
lacks are sent again.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

from cfdppy import CfdpState, IndicationConfig, LocalEntityConfig, PutRequest, RestrictedFilestore
from cfdppy.handler.source import SourceHandler
from cfdppy.mib import RemoteEntityConfigTable
from spacepackets.cfdp import ConditionCode, PduType, TransmissionMode
from spacepackets.cfdp.pdu import NakPdu
from spacepackets.seqcount import SeqCountProvider

from drivers.cfdp_link import (
    GROUND_ENTITY,
    CheckTimers,
    FaultLog,
    Indications,
    PduReader,
    entity_id,
    entity_time,
    pack_reply,
    remote_config,
    wrap_pdu,
)

log = logging.getLogger(__name__)
#: most segment requests one NAK may carry (a 256-byte PDU holds 30 with 4-byte offsets)
MAX_NAK_SEGMENTS = 64


@dataclass
class SenderStats:
    """What the source sent: PDUs, file-data bytes (first sends and resends)."""

    pdus: int = 0
    file_data_bytes: int = 0
    resent_bytes: int = 0
    rejected_inputs: int = 0


class FileSender:
    """CFDP source entity of module ``module`` (see module docstring).

    ``root``: the module's file store; the files it sends are named relative to it, and
    that relative name is what the Metadata PDU carries (never a host path, so the
    downlink does not depend on where the store is mounted)."""

    def __init__(self, module: int, root: Path, ack_interval_s: float = 5.0) -> None:
        self.module = module
        self.root = Path(root)
        self.faults = FaultLog()
        self.user = Indications(RestrictedFilestore(self.root))
        cfg = LocalEntityConfig(entity_id(module), IndicationConfig(), self.faults)
        table = RemoteEntityConfigTable([remote_config(GROUND_ENTITY, ack_interval_s)])
        self.handler = SourceHandler(cfg, self.user, table, CheckTimers(), SeqCountProvider(16))
        self.reader = PduReader(module, downlink=False)
        self.stats = SenderStats()
        self._seq = 0
        self._sent_offsets: set[int] = set()
        self._active = False

    def put(self, source_name: str, dest_name: str, t_s: float) -> None:
        """Start sending file ``source_name`` (relative to :attr:`root`); the ground stores
        it as ``dest_name``.

        Raises ValueError while a transfer is in progress or if ``source_name`` is not a
        relative path inside the store."""
        if self.busy:
            raise ValueError("a CFDP transfer is already in progress")
        name = Path(source_name)
        if name.is_absolute() or ".." in name.parts or not name.parts:
            raise ValueError(f"source_name={source_name!r}: expected a path inside the store")
        request = PutRequest(
            destination_id=entity_id(GROUND_ENTITY),
            source_file=name,
            dest_file=Path(dest_name),
            trans_mode=TransmissionMode.ACKNOWLEDGED,
            closure_requested=True,
        )
        with entity_time(t_s):
            self.handler.put_request(request)
        self.user.finished = None
        self._sent_offsets.clear()
        self._active = True

    @property
    def busy(self) -> bool:
        return self.handler.state != CfdpState.IDLE

    @property
    def delivered(self) -> bool:
        """The ground confirmed the file complete with its checksum (Finished, no error)."""
        f = self.user.finished
        return (
            f is not None
            and f.finished_params.condition_code == ConditionCode.NO_ERROR
            and not self.busy
        )

    @property
    def failed(self) -> str | None:
        """Why the last transfer ended without delivery; None if it did not (yet)."""
        f = self.user.finished
        if f is None or self.busy or self.delivered:
            return None
        return f.finished_params.condition_code.name

    def step(self, t_s: float) -> list[bytes]:
        """Advance the state machine at ``t_s``; the frames to transmit now."""
        if not self._active:
            return []
        with entity_time(t_s):
            self.handler.state_machine()
        return self._drain()

    def receive(self, data: bytes, t_s: float) -> list[bytes]:
        """Take uplink bytes at ``t_s``; returns frames to transmit in answer."""
        out: list[bytes] = []
        for pdu in self.reader.feed(data):
            if isinstance(pdu, NakPdu) and not self._nak_in_file(pdu):
                self.stats.rejected_inputs += 1
                continue
            with entity_time(t_s):
                try:
                    self.handler.state_machine(pdu)
                except Exception as error:  # a PDU not for this transaction or state
                    self.stats.rejected_inputs += 1
                    log.info("CFDP source ignored %s: %s", type(error).__name__, error)
                    continue
            out += self._drain()
        return out

    def _nak_in_file(self, nak: NakPdu) -> bool:
        """Every requested segment inside the file (or (0, 0), the metadata): a forged NAK
        for bytes that do not exist would make the handler read past the file or queue
        millions of PDUs."""
        size = self.handler.file_size
        if size is None:
            return False
        reqs = nak.segment_requests or []
        return len(reqs) <= MAX_NAK_SEGMENTS and all(
            (a == 0 and b == 0) or 0 <= a < b <= size for a, b in reqs
        )

    def _drain(self) -> list[bytes]:
        frames = []
        while (holder := self.handler.get_next_packet()) is not None:
            if holder.pdu_type == PduType.FILE_DATA:
                fd = holder.to_file_data_pdu()
                n = len(fd.file_data)
                self.stats.file_data_bytes += n
                if fd.offset in self._sent_offsets:
                    self.stats.resent_bytes += n
                self._sent_offsets.add(fd.offset)
            raw = pack_reply(holder.pdu)
            if raw is None:
                self.stats.rejected_inputs += 1
                continue
            frames.append(wrap_pdu(raw, self.module, self._seq, downlink=True))
            self._seq += 1
            self.stats.pdus += 1
        if not self.busy:
            self._active = False
        return frames
