"""The ground's CFDP destination entity for one module's file downlink (class 2).

:class:`FileReceiver` wraps cfdp-py's ``DestHandler`` (wire and timers in
:mod:`drivers.cfdp_link`). ``receive(data, t_s)`` takes downlink bytes as they arrive and
returns the frames to uplink (ACK of EOF, NAKs of the missing segments, Finished);
``step(t_s)`` runs the timers (NAK and Finished re-sends) and should be called regularly.
Files land in ``root``: a Metadata PDU whose destination name is not a plain file name
(``[A-Za-z0-9._-]``, no path, at most 64 characters) is rejected. A file counts as
received only when the Finished PDU says no error: cfdp-py compares the CRC-32 from the
EOF PDU with the CRC-32 of the bytes written.
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cfdppy import IndicationConfig, LocalEntityConfig, RestrictedFilestore
from cfdppy.handler.dest import DestHandler, LostSegmentTracker
from cfdppy.mib import RemoteEntityConfigTable
from spacepackets.cfdp import ConditionCode, FileStatus
from spacepackets.cfdp.pdu import MetadataPdu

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
_SAFE_NAME = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9._-]{0,63}")


class _DestHandler(DestHandler):
    """cfdp-py 0.7.0's ``DestHandler`` with a lost-segment tracker of each transaction's own.

    In 0.7.0 every transaction's parameters default to one ``LostSegmentTracker`` shared by
    all destination handlers of the process (a dataclass field default), so segments left
    from an earlier or a hostile transaction, or another module's, are NAKed again and a
    good transfer never completes. Each new parameter set gets a fresh tracker here.
    """

    @property
    def _params(self) -> Any:
        return self.__params

    @_params.setter
    def _params(self, params: Any) -> None:
        params.acked_params.lost_seg_tracker = LostSegmentTracker()
        self.__params = params


@dataclass
class ReceiverStats:
    pdus_in: int = 0
    pdus_out: int = 0
    rejected_inputs: int = 0
    bad_names: int = 0


class FileReceiver:
    """CFDP destination entity for ``module``'s downlink, storing files under ``root``."""

    def __init__(self, module: int, root: Path, ack_interval_s: float = 5.0) -> None:
        self.module = module
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        self.faults = FaultLog()
        self.user = Indications(RestrictedFilestore(self.root))
        cfg = LocalEntityConfig(entity_id(GROUND_ENTITY), IndicationConfig(), self.faults)
        table = RemoteEntityConfigTable([remote_config(module, ack_interval_s)])
        self.handler = _DestHandler(cfg, self.user, table, CheckTimers())
        self.reader = PduReader(module, downlink=True)
        self.stats = ReceiverStats()
        self._seq = 0
        self._name: str | None = None
        self.received: list[Path] = []

    @property
    def rejected(self) -> dict[str, int]:
        """Dropped inputs by reason (framing, packet, PDU, state)."""
        out = dict(self.reader.rejected)
        if self.stats.rejected_inputs:
            out["state"] = self.stats.rejected_inputs
        if self.stats.bad_names:
            out["bad_name"] = self.stats.bad_names
        return out

    def receive(self, data: bytes, t_s: float) -> list[bytes]:
        """Downlink bytes at ``t_s``; the frames to uplink in answer."""
        out: list[bytes] = []
        for pdu in self.reader.feed(data):
            self.stats.pdus_in += 1
            if isinstance(pdu, MetadataPdu):
                name = pdu.dest_file_name or ""
                if not _SAFE_NAME.fullmatch(name):
                    self.stats.bad_names += 1
                    continue
                self._name = name
            with entity_time(t_s):
                try:
                    self.handler.state_machine(pdu)
                except Exception as error:  # valid PDU, wrong transaction or state
                    self.stats.rejected_inputs += 1
                    log.info("CFDP destination ignored %s: %s", type(error).__name__, error)
            out += self._drain()
        return out

    def step(self, t_s: float) -> list[bytes]:
        """Run the timers at ``t_s``; frames to uplink."""
        with entity_time(t_s):
            try:
                self.handler.state_machine()
            except Exception as error:
                self.stats.rejected_inputs += 1
                log.info("CFDP destination step: %s: %s", type(error).__name__, error)
        return self._drain()

    def _drain(self) -> list[bytes]:
        frames = []
        while (holder := self.handler.get_next_packet()) is not None:
            raw = pack_reply(holder.pdu)
            if raw is None:
                self.stats.rejected_inputs += 1
                continue
            frames.append(wrap_pdu(raw, self.module, self._seq, downlink=False))
            self._seq += 1
            self.stats.pdus_out += 1
        f = self.user.finished
        if f is not None and self._name is not None:
            p = f.finished_params
            if (
                p.condition_code == ConditionCode.NO_ERROR
                and p.file_status == FileStatus.FILE_RETAINED
            ):
                path = self.root / self._name
                if path not in self.received:
                    self.received.append(path)
            self._name = None
        return frames
