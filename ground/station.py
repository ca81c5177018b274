"""The ground station: builds authenticated telecommands and archives what comes down.

:class:`GroundStation` is the ground end of every module's link. Uplink: a command name
and arguments are validated against the :class:`~ground.dictionary.Dictionary`, encoded
as PUS TC[8,1] (or the TC[8,200] arm of a critical command, TC[17,1] ping, TC[11,4]
schedule), authenticated with the module's key and the next sequence number from a
:class:`SequenceStore`, and KISS-framed. Downlink: byte chunks from a module's link are
deframed, every frame is archived raw, and good packets are decoded (names and units
from the dictionary) and archived with their samples and events; beacon packets
(``drivers.ccsds.beacon``) are archived as beacons. The archive commits in
batches (:mod:`ground.archive`, "Durability"); :meth:`GroundStation.flush` /
:meth:`GroundStation.close` commit the rest — call one before reading the file elsewhere.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drivers.ccsds import pus
from drivers.ccsds.auth import check_key_strength, rekey_salt, wrap_key
from drivers.ccsds.beacon import Beacon, beacon_apid, parse_beacon, peek_beacon
from drivers.ccsds.errors import DecodeCounters, DecodeError, DecodeReason
from drivers.ccsds.framing import KissDeframer, encode_frame
from drivers.ccsds.packets import (
    SEQ_COUNT_MODULO,
    TmPacket,
    build_plain_tc,
    build_tc,
    module_apid,
    parse_tm,
)
from ground.archive import Archive
from ground.dictionary import Dictionary

#: the link's own commands (``fsw.apps.comms``; executed by the module's acceptor)
RESYNC_COMMAND = "comms.RESYNC"
REKEY_COMMAND = "comms.REKEY"


class SequenceStore:
    """Next telecommand sequence number per module (in memory, or in a JSON file).

    The file variant writes the new value *before* the frame is handed out (atomic
    replace), so a crash can skip numbers but never reuse one — reuse would be a replay.
    """

    def __init__(self, path: str | Path | None = None, start: int = 1) -> None:
        self.path = Path(path) if path is not None else None
        self._next: dict[str, int] = {}
        self._start = start
        if self.path is not None and self.path.exists():
            try:
                data = json.loads(self.path.read_text())
                self._next = {str(k): int(v) for k, v in data.items()}
            except (ValueError, AttributeError) as error:
                raise ValueError(f"sequence file {str(self.path)!r} is corrupt: {error}") from None

    def detached(self) -> SequenceStore:
        """An in-memory copy: ``take`` on it never touches the file (``--dry-run``)."""
        copy = SequenceStore(None, self._start)
        copy._next = dict(self._next)
        return copy

    def peek(self, module: int) -> int:
        return self._next.get(str(module), self._start)

    def take(self, module: int) -> int:
        seq = self.peek(module)
        if seq >= 2**64:
            raise ValueError(f"module {module}: sequence numbers exhausted; re-key the module")
        self._next[str(module)] = seq + 1
        self._write()
        return seq

    def restart(self, module: int) -> None:
        """Start ``module``'s numbers again at the first one. Only after a re-key the module
        confirmed (``comms.LINK_REKEYED``): its window under the new key is empty, and no
        number under the old key can be built any more (the old key file is replaced)."""
        self._next[str(module)] = self._start
        self._write()

    def _write(self) -> None:
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            tmp = self.path.with_suffix(".tmp")
            tmp.write_text(json.dumps(self._next))
            os.replace(tmp, self.path)


@dataclass(frozen=True, slots=True)
class Uplink:
    """A telecommand ready for the link: the KISS frame, its packet and what it is."""

    module: int
    frame: bytes
    packet: bytes
    sequence_number: int
    kind: str
    command: str | None
    args: list[tuple[str, Any]]


@dataclass(frozen=True, slots=True)
class Received:
    """One decoded telemetry packet as archived."""

    module: int
    tm: TmPacket
    decoded: dict[str, Any]


class GroundStation:
    """Ground end of the links to every module (see module docstring)."""

    def __init__(
        self,
        dictionary: Dictionary,
        keys: Mapping[int, bytes],
        archive: Archive | None = None,
        sequences: SequenceStore | None = None,
        source_id: int = 0,
    ) -> None:
        self.dictionary = dictionary
        self.keys = dict(keys)
        self.archive = archive if archive is not None else Archive()
        self.sequences = sequences if sequences is not None else SequenceStore()
        self.source_id = source_id
        self._deframers: dict[int, KissDeframer] = {}
        self.counters: dict[int, DecodeCounters] = {}
        #: sequence number → (module, command name) of every TC sent, for verification
        self.sent: dict[tuple[int, int], str] = {}
        #: called with (module, packet) for every packet that decoded (live consoles:
        #: ``ground.yamcs.link.YamcsTmForwarder``); a failing one never stops archiving
        self.forwarders: list[Callable[[int, bytes], None]] = []
        self.forward_errors = 0

    # ------------------------------------------------------------------ uplink
    def _key(self, module: int) -> bytes:
        module_apid(module)
        if module not in self.keys:
            raise ValueError(f"no key loaded for module {module}")
        return self.keys[module]

    def _build(
        self,
        module: int,
        service: int,
        subtype: int,
        payload: bytes,
        kind: str,
        command: str | None,
        args: list[tuple[str, Any]],
    ) -> Uplink:
        key = self._key(module)
        seq = self.sequences.take(module)
        count = seq % SEQ_COUNT_MODULO  # CCSDS count follows the security sequence number
        packet = build_tc(
            module_apid(module),
            count,
            service,
            subtype,
            payload,
            key=key,
            spi=module,
            sequence_number=seq,
            source_id=self.source_id,
        )
        self.sent[(module, seq)] = command or kind
        return Uplink(module, encode_frame(packet), packet, seq, kind, command, args)

    def command(
        self,
        module: int,
        name: str,
        args: Mapping[str, Any] | Sequence[str] = (),
        *,
        arm: bool = False,
    ) -> Uplink:
        """Validate and build TC[8,1] (or with ``arm=True`` the TC[8,200] that arms it)."""
        cmd, wire_args = self.dictionary.encode_args(name, args)
        if arm:
            if not cmd.critical:
                raise ValueError(f"{cmd.name} is not a critical command; it needs no arm")
            payload = pus.encode_arm(cmd.opcode, wire_args)
            return self._build(module, 8, pus.ARM_FUNCTION, payload, "arm", cmd.name, wire_args)
        payload = pus.encode_function(cmd.opcode, wire_args)
        return self._build(
            module, 8, pus.PERFORM_FUNCTION, payload, "function", cmd.name, wire_args
        )

    def rekey(self, module: int, new_key: bytes, *, arm: bool = False) -> Uplink:
        """``comms.REKEY`` (with ``arm=True``: its TC[8,200] arm) carrying ``new_key``
        wrapped under the module's current key (``drivers.ccsds.auth.wrap_key``, salt
        :func:`~drivers.ccsds.auth.rekey_salt`: the arm and the command carry the same
        argument); the command is authenticated under the current key. ValueError for a
        weak new key or one equal to the current key."""
        old = self._key(module)
        new_key = check_key_strength(new_key, "new key")
        if new_key == old:
            raise ValueError(f"new key for module {module} equals its current key")
        wrapped = wrap_key(old, new_key, salt=rekey_salt(old, new_key))
        return self.command(module, REKEY_COMMAND, {"wrapped_key": wrapped}, arm=arm)

    def resync(self, module: int, nonce: int) -> Uplink:
        """``comms.RESYNC`` with the nonce of the module's ``LINK_RESYNC_REQUIRED`` event."""
        return self.command(module, RESYNC_COMMAND, {"nonce": int(nonce)})

    def ping(self, module: int) -> Uplink:
        return self._build(module, 17, pus.PING, b"", "ping", None, [])

    def schedule(
        self, module: int, items: Sequence[tuple[float, str, Mapping[str, Any] | Sequence[str]]]
    ) -> Uplink:
        """TC[11,4]: ``items`` of (release t_s, command, args); critical commands refused."""
        activities = []
        for i, (t_s, name, args) in enumerate(items):
            cmd, wire_args = self.dictionary.encode_args(name, args)
            if cmd.critical:
                raise ValueError(f"schedule item {i}: {cmd.name} is critical; send it live")
            inner = build_plain_tc(
                module_apid(module),
                0,
                8,
                pus.PERFORM_FUNCTION,
                pus.encode_function(cmd.opcode, wire_args),
                source_id=self.source_id,
            )
            activities.append((float(t_s), inner))
        payload = pus.encode_schedule_insert(activities)
        return self._build(module, 11, pus.SCHEDULE_INSERT, payload, "schedule", None, [])

    # ------------------------------------------------------------------ downlink
    def receive(
        self, module: int, rx_t_s: float, data: bytes
    ) -> list[Received | Beacon | DecodeError]:
        """Feed bytes from ``module``'s link; archive every frame; return what decoded."""
        deframer = self._deframers.get(module)
        if deframer is None:
            deframer = self._deframers[module] = KissDeframer()
        counters = self.counters.get(module)
        if counters is None:
            counters = self.counters[module] = DecodeCounters()
        out: list[Received | Beacon | DecodeError] = []
        for item in deframer.feed(data):
            if isinstance(item, DecodeError):
                counters.count(item)
                self.archive.record_frame(rx_t_s, module, item.raw, item.reason.value, item.detail)
                out.append(item)
                continue
            out.append(self._packet(module, rx_t_s, item, counters))
        self.archive.maybe_commit()
        return out

    def flush(self) -> None:
        """Commit everything archived so far (the archive batches its commits)."""
        self.archive.flush()

    def close(self) -> None:
        """Commit and close the archive."""
        self.archive.close()

    def _beacon(
        self, module: int, rx_t_s: float, packet: bytes, counters: DecodeCounters
    ) -> Beacon | DecodeError:
        try:
            beacon = parse_beacon(packet)
        except DecodeError as error:
            counters.count(error)
            self.archive.record_frame(rx_t_s, module, packet, error.reason.value, error.detail)
            error.raw = packet
            return error
        counters.ok += 1
        frame_id = self.archive.record_frame(rx_t_s, module, packet, "ok", "beacon")
        self.archive.record_beacon(
            frame_id, module, beacon_apid(beacon.module), rx_t_s, beacon.text
        )
        self._forward(module, packet)
        return beacon

    def _forward(self, module: int, packet: bytes) -> None:
        for forward in self.forwarders:
            try:
                forward(module, packet)
            except Exception:  # a console going away never costs the archive a packet
                self.forward_errors += 1

    def _packet(
        self, module: int, rx_t_s: float, packet: bytes, counters: DecodeCounters
    ) -> Received | Beacon | DecodeError:
        if peek_beacon(packet):
            return self._beacon(module, rx_t_s, packet, counters)
        try:
            tm = parse_tm(packet)
        except DecodeError as error:
            counters.count(error)
            self.archive.record_frame(rx_t_s, module, packet, error.reason.value, error.detail)
            error.raw = packet
            return error
        status, detail = "ok", ""
        samples: list[tuple[str, int, Any, str]] = []
        events: list[tuple[int, str, str, str, list[Any]]] = []
        try:
            payload = pus.decode_tm_payload(tm)
            decoded = self._describe(tm, payload, samples, events)
            counters.ok += 1
        except DecodeError as error:
            counters.count(error)
            status, detail = error.reason.value, error.detail
            decoded = {"error": str(error), "source_data": tm.source_data.hex()}
        frame_id = self.archive.record_frame(rx_t_s, module, packet, status, detail)
        source = tm.apid  # the CRC-checked APID names the source module
        self.archive.record_packet(frame_id, source, tm, rx_t_s, decoded, samples, events)
        if status == "ok" and self.forwarders:
            self._forward(module, packet)
        return Received(source, tm, decoded)

    def _describe(
        self,
        tm: TmPacket,
        payload: pus.TmPayload,
        samples: list[tuple[str, int, Any, str]],
        events: list[tuple[int, str, str, str, list[Any]]],
    ) -> dict[str, Any]:
        if isinstance(payload, pus.StructureReport):
            return self._structure(payload, samples)
        if isinstance(payload, pus.HousekeepingReport):  # tagged: crosslink, map parts
            rows: list[dict[str, Any]] = []
            for channel_id, wire_type, value in payload.samples:
                chan = self.dictionary.channel_by_id(channel_id)
                name = chan.name if chan is not None else f"unknown.{channel_id}"
                rows.append({"channel": name, "id": channel_id, "type": wire_type, "value": value})
            return {"kind": "tagged", "structure_id": payload.structure_id, "samples": rows}
        if isinstance(payload, pus.EventReport):
            ev = self.dictionary.event_by_id(payload.event_id)
            if ev is None or ev.arg_types is None:
                what = "not in the dictionary" if ev is None else "declared without arg_types"
                raise DecodeError(
                    DecodeReason.BAD_PAYLOAD, f"event id {payload.event_id} is {what}"
                )
            args = pus.decode_event_args(payload, ev.arg_types)
            name, severity, text = self.dictionary.event_text(payload.event_id, args)
            severity = severity or payload.severity.name
            events.append((payload.event_id, name, severity, text, args))
            return {"kind": "event", "event": name, "severity": severity, "text": text}
        if isinstance(payload, pus.VerificationReport):
            return {
                "kind": "verification",
                "stage": payload.kind.name.lower(),
                "request_id": payload.request_id.hex(),
                "sequence_number": payload.sequence_number,
                "command": self.sent.get((tm.apid, payload.sequence_number)),
                "failure_code": payload.failure_code,
                "failure_data": [v for _, v in payload.failure_data],
            }
        return {"kind": "ping_reply"}

    def _structure(
        self, report: pus.StructureReport, samples: list[tuple[str, int, Any, str]]
    ) -> dict[str, Any]:
        """Samples of a declared structure: one per parameter whose validity bit is set."""
        sdef = self.dictionary.structure(report.structure_id)
        if sdef is None:
            raise DecodeError(
                DecodeReason.BAD_PAYLOAD, f"structure id {report.structure_id} is not declared"
            )
        values = pus.decode_structure(report, sdef.types)
        rows: list[dict[str, Any]] = []
        for i, (name, value) in enumerate(zip(sdef.parameters, values, strict=True)):
            if not report.valid_mask >> i & 1:
                continue
            chan = self.dictionary.telemetry[name]
            if chan.type == "record":
                try:
                    value = json.loads(value)
                except json.JSONDecodeError:
                    raise DecodeError(
                        DecodeReason.BAD_VALUE, f"{name}: record is not JSON"
                    ) from None
            samples.append((name, chan.id, value, chan.units))
            rows.append({"channel": name, "id": chan.id, "value": value, "units": chan.units})
        return {"kind": "housekeeping", "structure_id": report.structure_id, "samples": rows}

    def decode_counters(self) -> dict[str, dict[str, int]]:
        return {str(m): c.as_dict() for m, c in sorted(self.counters.items())}


__all__ = ["DecodeReason", "GroundStation", "Received", "SequenceStore", "Uplink"]
