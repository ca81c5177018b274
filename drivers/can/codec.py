"""Encode and decode the module's CAN frames with cantools, from ``bolas.dbc``.

Addressing: a frame identifier is ``base_id + node`` where ``base_id`` is the DBC
message's identifier (low 4 bits zero) and ``node`` 0..15 the device instance (the three
reaction wheels are nodes 0, 1, 2). The DBC also lists each node instance (``WHEEL_CMD_1``
…) so that any CAN tool decodes every frame; the codec checks each has its base message's
layout and works from the base messages. Integrity on top of the CAN link CRC (end-to-end, in
the spirit of AUTOSAR E2E): every message ends with ``Crc`` = CRC-8 (crcmod predefined
``"crc-8"``: polynomial 0x07, initial 0, not reflected, check 0xF4) over the identifier
(2 bytes, little-endian) and every data byte but the last, and carries a 4-bit
``Counter`` that a reply echoes. Valid ranges are the DBC signal ``[min|max]``.

The layouts come from cantools' parse of the DBC; the per-frame work is done by codecs
compiled from those definitions at load time (``drivers.can.fastcodec``: shift-and-mask
per signal, results identical to cantools', several times faster; cantools itself for any
message they do not support). Encoding (strict) and decoding are pure functions of their
inputs and most frames on a lock-step bus repeat (queries differ only in a 4-bit counter),
so both are memoised (bounded, exact: a hit returns what the computation would; decoded
signals are handed out as a fresh dict each time); decoding only for the messages the OBC
sends (requests), since telemetry carrying live values seldom repeats.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import cantools
import crcmod.predefined

from drivers.can.fastcodec import (
    CompiledMessageCodec,
    MessageCodec,
    compile_message,
    signal_defaults,
)
from drivers.can.fastcodec import raw_bounds as _raw_bounds
from drivers.errors import CanDecodeError
from hal.transport import CanFilter, CanFrame, make_can_frame

DBC_PATH = Path(__file__).with_name("bolas.dbc")
CRC8 = crcmod.predefined.mkPredefinedCrcFun("crc-8")
NODE_MASK = 0x00F
#: Entries kept by each of the codec's memos (frames by values, signals by frame bytes).
MEMO_SIZE = 4096


@dataclass(frozen=True, slots=True)
class DecodedFrame:
    """A decoded frame: DBC message ``name``, device ``node``, physical ``signals``."""

    name: str
    node: int
    signals: dict[str, float]


_set_name, _set_node, _set_signals = (
    DecodedFrame.__dict__[f].__set__
    for f in ("name", "node", "signals")  # type: ignore[attr-defined]
)


def c_crc(crcfun: Any) -> tuple[Any, bytes] | None:
    """``(fun, table)`` so that ``fun(data, crc, table) == crcfun(data, crc)``: the C routine
    of crcmod's extension without its Python wrapper; None when crcmod runs without its C
    extension or the CRC has a final XOR (then call ``crcfun`` itself)."""
    if crcfun.__closure__ is not None or len(crcfun.__defaults__ or ()) != 3:
        return None
    _, table, fun = crcfun.__defaults__
    if not isinstance(table, bytes) or type(fun).__name__ != "builtin_function_or_method":
        return None
    return fun, table


_CRC8_C = c_crc(CRC8)


def _layout(message: Any) -> tuple[Any, ...]:
    """What makes two DBC messages one wire format: length, FD, and every signal."""
    return (
        message.length,
        message.is_fd,
        tuple(
            (s.name, s.start, s.length, s.byte_order, s.is_signed, s.scale, s.offset,
             s.minimum, s.maximum, s.unit)
            for s in message.signals
        ),
    )  # fmt: skip


def _new_decoded(name: str, node: int, signals: dict[str, Any]) -> DecodedFrame:
    d = object.__new__(DecodedFrame)
    _set_name(d, name)
    _set_node(d, node)
    _set_signals(d, signals)
    return d


def frame_crc(arbitration_id: int, data: bytes) -> int:
    """The CRC-8 a frame with these identifier and data must carry in its last byte."""
    return CRC8(arbitration_id.to_bytes(2, "little") + bytes(data[:-1]))


class CanCodec:
    """Codec for every message of one DBC file (default: ``drivers/can/bolas.dbc``)."""

    def __init__(self, dbc_path: Path = DBC_PATH, memo_senders: tuple[str, ...] = ("OBC",)) -> None:
        """``memo_senders``: DBC nodes whose messages' decoding is memoised (requests
        repeat; telemetry carrying live values rarely does, so memoising it only costs)."""
        db = cantools.database.load_file(str(dbc_path))
        if not isinstance(db, cantools.database.can.Database):
            raise ValueError(f"{dbc_path} is not a CAN database")
        self.db = db
        instances = [m for m in db.messages if m.frame_id & NODE_MASK]
        bases = [m for m in db.messages if not m.frame_id & NODE_MASK]
        self._by_name = {m.name: m for m in bases}
        self._by_base = {m.frame_id: m for m in bases}
        for inst in instances:  # node instances: the DBC lists them for other tools
            base = self._by_base.get(inst.frame_id & ~NODE_MASK)
            if base is None or _layout(base) != _layout(inst):
                raise ValueError(
                    f"DBC message {inst.name} id 0x{inst.frame_id:x} is no node instance of "
                    f"a message with the same layout"
                )
        self._ranges: dict[str, list[tuple[str, float, float, float]]] = {}
        self._defaults: dict[str, dict[str, float]] = {}
        self._raw_bounds: dict[str, dict[str, tuple[float, float]]] = {}
        for m in bases:
            self._raw_bounds[m.name] = {s.name: _raw_bounds(s) for s in m.signals}
            # a signal not given is sent as 0, or its minimum when 0 is outside its range
            self._defaults[m.name] = signal_defaults(m)
            if m.frame_id & NODE_MASK:
                raise ValueError(f"DBC message {m.name} id 0x{m.frame_id:x} has node bits set")
            names = [s.name for s in m.signals]
            if "Counter" not in names or "Crc" not in names:
                raise ValueError(f"DBC message {m.name} lacks a Counter or Crc signal")
            crc = m.get_signal_by_name("Crc")
            if crc.start != 8 * (m.length - 1) or crc.length != 8:
                raise ValueError(f"DBC message {m.name}: Crc must be the last byte")
            self._ranges[m.name] = [
                (s.name, float(s.minimum), float(s.maximum), 0.5 * abs(float(s.scale)))
                for s in m.signals
                if s.minimum is not None and s.maximum is not None and s.name != "Crc"
            ]
        #: name → codec of the message's signals (compiled from cantools' definitions)
        self.message_codecs: dict[str, MessageCodec] = {m.name: compile_message(m) for m in bases}
        # per-frame tables: name → (encode strict(signals), lenient(signals), base id, FD);
        # base id → (decode(data), name, length)
        self._enc: dict[str, tuple[Any, Any, int, bool]] = {}
        self._dec: dict[int, tuple[Any, str, int]] = {}
        for m in bases:
            c = self.message_codecs[m.name]
            if isinstance(c, CompiledMessageCodec):
                strict_enc, lenient_enc, dec = c.encode_strict, c.encode_lenient, c.decoder
            else:
                strict_enc = functools.partial(c.encode, strict=True)
                lenient_enc = functools.partial(c.encode, strict=False)
                dec = c.decode
            self._enc[m.name] = (strict_enc, lenient_enc, int(m.frame_id), bool(m.is_fd))
            self._dec[int(m.frame_id)] = (dec, m.name, int(m.length))
        self._range_checks: dict[str, Any] = {}
        # memos of pure functions (see encode/decode), cleared when MEMO_SIZE entries full
        self._enc_memo: dict[Any, CanFrame] = {}
        self._dec_memo: dict[tuple[int, bytes], tuple[str, dict[str, Any]]] = {}
        self._memo_bases = frozenset(
            int(m.frame_id) for m in self.db.messages if set(m.senders) & set(memo_senders)
        )
        #: CRC-8 as ``crc(data, init, table)``: crcmod's C routine called directly
        self._crc_c: tuple[Any, bytes] = _CRC8_C or (lambda d, i, _t: CRC8(d, i), b"")
        #: identifier → CRC-8 register after its 2 bytes
        self._id_crc = {i: CRC8(i.to_bytes(2, "little")) for i in range(0x800)}

    def message(self, name: str) -> Any:
        """The cantools message ``name``."""
        try:
            return self._by_name[name]
        except KeyError:
            raise ValueError(f"no CAN message named {name!r} in the DBC") from None

    def frame_id(self, name: str, node: int) -> int:
        """Identifier of message ``name`` for device ``node``."""
        if not 0 <= node <= NODE_MASK:
            raise ValueError(f"CAN node {node} outside 0..{NODE_MASK}")
        return int(self.message(name).frame_id) + node

    def filter_for(self, name: str, node: int) -> CanFilter:
        """Acceptance filter for exactly message ``name`` of ``node``."""
        return CanFilter(self.frame_id(name, node), 0x7FF, extended=False)

    def encode(
        self, name: str, node: int, signals: dict[str, float], strict: bool = True
    ) -> CanFrame:
        """A frame of message ``name`` to/from ``node``; ``Crc`` is computed here.

        Signals not in ``signals`` are sent as 0 (or their DBC minimum when 0 is outside
        the range).
        ``strict``: reject values outside the DBC ranges (the device side of an emulator
        passes False to send deliberately bad values; values beyond what the bits can hold
        are clipped to the representable range).
        """
        if strict:
            # requests repeat (queries, held setpoints): the frame is a pure function of
            # (name, node, values), so an identical call gets the frame made last time
            try:
                key: Any = (name, node, tuple(signals.items()))
                hit = self._enc_memo.get(key)
            except TypeError:  # an unhashable value: encode without the memo
                key = hit = None
            if hit is not None:
                return hit
            frame = self._encode(name, node, signals, strict)
            if key is not None:
                if len(self._enc_memo) >= MEMO_SIZE:
                    self._enc_memo.clear()
                self._enc_memo[key] = frame
            return frame
        return self._encode(name, node, signals, strict)

    def _encode(self, name: str, node: int, signals: dict[str, float], strict: bool) -> CanFrame:
        entry = self._enc.get(name)
        if entry is None:
            self.message(name)  # raises the error naming it
        strict_enc, lenient_enc, base, is_fd = entry  # type: ignore[misc]
        if not 0 <= node <= NODE_MASK:
            raise ValueError(f"CAN node {node} outside 0..{NODE_MASK}")
        try:
            body = strict_enc(signals) if strict else lenient_enc(signals)
        except (ValueError, OverflowError, TypeError) as error:
            raise ValueError(f"cannot encode CAN message {name}: {error}") from error
        fid = base + node
        crc, table = self._crc_c
        return make_can_frame(fid, body + bytes((crc(body, self._id_crc[fid], table),)), False,
                              is_fd)  # fmt: skip

    def decode(self, frame: CanFrame) -> DecodedFrame:
        """Decode ``frame``. Raises CanDecodeError (unknown id, bad length or CRC)."""
        aid = frame.arbitration_id
        if frame.is_extended_id:
            raise CanDecodeError(f"extended identifier 0x{aid:x} not used")
        data = frame.data
        key = (aid, data) if type(data) is bytes and aid & ~NODE_MASK in self._memo_bases else None
        if key is not None:
            hit = self._dec_memo.get(key)
            if hit is not None:  # the same good frame as before: same signals (a copy)
                return _new_decoded(hit[0], aid & NODE_MASK, dict(hit[1]))
        entry = self._dec.get(aid & ~NODE_MASK)
        if entry is None:
            raise CanDecodeError(f"unknown CAN identifier 0x{aid:03x}")
        dec, name, length = entry
        if len(data) != length:
            raise CanDecodeError(f"{name}: {len(data)} data bytes, expected {length}")
        crc, table = self._crc_c
        if data[-1] != crc(data[:-1], self._id_crc[aid], table):
            raise CanDecodeError(f"{name}: CRC-8 mismatch")
        try:
            signals = dec(data)
        except (cantools.database.DecodeError, ValueError) as error:
            raise CanDecodeError(f"{name}: {error}") from error
        if key is not None:
            if len(self._dec_memo) >= MEMO_SIZE:
                self._dec_memo.clear()
            self._dec_memo[key] = (name, dict(signals))
        return _new_decoded(name, aid & NODE_MASK, signals)

    def out_of_range(self, name: str, signals: dict[str, float]) -> tuple[str, ...]:
        """Names of the signals of ``name`` outside their DBC ``[min|max]`` (or not finite).

        A tolerance of half a scale step admits the rounding of an in-range value.
        """
        check = self._range_checks.get(name)
        if check is None:
            check = self._range_checks[name] = _compile_range_check(self._ranges[name])
        result: tuple[str, ...] = check(signals)
        return result


def _compile_range_check(ranges: list[tuple[str, float, float, float]]) -> Any:
    """``check(signals)`` → names outside ``[lo - tol, hi + tol]`` (NaN too), generated
    straight-line code for one message (same bounds as the loop it replaces)."""
    lines = ["def check(signals):", "    get = signals.get", "    bad = None"]
    for sig_name, lo, hi, tol in ranges:
        lines += [
            f"    v = get({sig_name!r})",
            f"    if v is not None and not ({lo - tol!r} <= v <= {hi + tol!r}):",
            f"        bad = (bad or ()) + ({sig_name!r},)",
        ]
    lines.append("    return bad or ()")
    ns: dict[str, Any] = {}
    exec("\n".join(lines) + "\n", ns)
    return ns["check"]


@cache
def default_codec() -> CanCodec:
    """The codec of ``drivers/can/bolas.dbc`` (loaded once per process)."""
    return CanCodec()
