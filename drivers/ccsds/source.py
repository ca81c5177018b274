"""The flight side's telemetry packetizer: one per module, counting per APID.

:class:`TelemetrySource` builds the module's TM packets with a CCSDS sequence count that
increments by one per packet and wraps at 16384 (what the ground's gap detection relies
on), and a PUS message counter per (service, subtype) as PUS-C §7.4.3.1 asks (u16, wraps).
Pure: the caller passes ``t_s`` from its clock and sends the returned bytes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from drivers.ccsds import pus
from drivers.ccsds.auth import FAILURE_CODES, Accepted, Rejected
from drivers.ccsds.framing import encode_frame
from drivers.ccsds.packets import SEQ_COUNT_MODULO, TcPacket, build_tm, module_apid, request_id


class TelemetrySource:
    """Telemetry packets of module ``module`` (APID = :func:`module_apid`)."""

    def __init__(self, module: int, first_seq: int = 0) -> None:
        self.module = module
        self.apid = module_apid(module)
        if not 0 <= first_seq < SEQ_COUNT_MODULO:
            raise ValueError(f"first_seq={first_seq} is not a 14-bit count")
        self.seq_count = first_seq
        self._message_counters: dict[tuple[int, int], int] = {}
        self.packets_built = 0

    def packet(self, service: int, subtype: int, t_s: float, data: bytes = b"") -> bytes:
        """One TM packet; advances the sequence count."""
        key = (service, subtype)
        counter = self._message_counters.get(key, 0)
        raw = build_tm(
            self.apid, self.seq_count, service, subtype, t_s, data, message_counter=counter
        )
        self._message_counters[key] = (counter + 1) % 2**16
        self.seq_count = (self.seq_count + 1) % SEQ_COUNT_MODULO
        self.packets_built += 1
        return raw

    def frame(self, service: int, subtype: int, t_s: float, data: bytes = b"") -> bytes:
        """Same as :meth:`packet`, KISS-framed for the radio."""
        return encode_frame(self.packet(service, subtype, t_s, data))

    def housekeeping(
        self, t_s: float, samples: Sequence[tuple[int, str, Any]], structure_id: int = 0
    ) -> bytes:
        """TM[3,25] of a tagged structure: (channel id, wire type, value) samples."""
        return self.packet(3, pus.HK_REPORT, t_s, pus.encode_housekeeping(structure_id, samples))

    def structure(
        self,
        t_s: float,
        structure_id: int,
        valid_mask: int,
        values: Sequence[tuple[str, Any]],
    ) -> bytes:
        """TM[3,25] of a declared structure: validity mask, then (declared type, value)s."""
        data = pus.encode_structure(structure_id, valid_mask, values)
        return self.packet(3, pus.HK_REPORT, t_s, data)

    def event(
        self,
        t_s: float,
        event_id: int,
        args: Sequence[tuple[str, Any]] = (),
        severity: pus.Severity = pus.Severity.INFO,
    ) -> bytes:
        """TM[5,severity]; ``args`` as (declared type, value), in the event's order."""
        return self.packet(5, int(severity), t_s, pus.encode_event(event_id, args))

    def verification(
        self,
        t_s: float,
        stage: pus.Verification,
        tc: TcPacket,
        failure_code: int | None = None,
        failure_data: Sequence[tuple[str, Any]] = (),
    ) -> bytes:
        """TM[1,stage] about telecommand ``tc``."""
        data = pus.encode_verification(
            stage, request_id(tc), tc.sequence_number or 0, failure_code, failure_data
        )
        return self.packet(1, int(stage), t_s, data)

    def acceptance(self, t_s: float, result: Accepted | Rejected) -> bytes | None:
        """TM[1,1] for an accepted TC, TM[1,2] (failure code from
        :data:`~drivers.ccsds.auth.FAILURE_CODES`, the detail as a str) for a rejected one;
        ``None`` for bytes that did not even parse (there is no request id to report)."""
        if isinstance(result, Accepted):
            return self.verification(t_s, pus.Verification.ACCEPTANCE_SUCCESS, result.packet)
        if result.packet is None:
            return None
        return self.verification(
            t_s,
            pus.Verification.ACCEPTANCE_FAILURE,
            result.packet,
            FAILURE_CODES[result.reason],
            [("str", result.reason.value)],
        )

    def ping_reply(self, t_s: float) -> bytes:
        """TM[17,2]."""
        return self.packet(17, pus.PING_REPLY, t_s)
