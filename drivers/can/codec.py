"""Encode and decode the module's CAN frames with cantools, from ``bolas.dbc``.

Addressing: a frame identifier is ``base_id + node`` where ``base_id`` is the DBC
message's identifier (low 4 bits zero) and ``node`` 0..15 the device instance (the three
reaction wheels are nodes 0, 1, 2). Integrity on top of the CAN link CRC (end-to-end, in
the spirit of AUTOSAR E2E): every message ends with ``Crc`` = CRC-8 (crcmod predefined
``"crc-8"``: polynomial 0x07, initial 0, not reflected, check 0xF4) over the identifier
(2 bytes, little-endian) and every data byte but the last, and carries a 4-bit
``Counter`` that a reply echoes. Valid ranges are the DBC signal ``[min|max]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import cantools
import crcmod.predefined

from drivers.errors import CanDecodeError
from hal.transport import CanFilter, CanFrame

DBC_PATH = Path(__file__).with_name("bolas.dbc")
CRC8 = crcmod.predefined.mkPredefinedCrcFun("crc-8")
NODE_MASK = 0x00F


@dataclass(frozen=True, slots=True)
class DecodedFrame:
    """A decoded frame: DBC message ``name``, device ``node``, physical ``signals``."""

    name: str
    node: int
    signals: dict[str, float]


def frame_crc(arbitration_id: int, data: bytes) -> int:
    """The CRC-8 a frame with these identifier and data must carry in its last byte."""
    return CRC8(arbitration_id.to_bytes(2, "little") + bytes(data[:-1]))


class CanCodec:
    """Codec for every message of one DBC file (default: ``drivers/can/bolas.dbc``)."""

    def __init__(self, dbc_path: Path = DBC_PATH) -> None:
        db = cantools.database.load_file(str(dbc_path))
        if not isinstance(db, cantools.database.can.Database):
            raise ValueError(f"{dbc_path} is not a CAN database")
        self.db = db
        self._by_name = {m.name: m for m in self.db.messages}
        self._by_base = {m.frame_id: m for m in self.db.messages}
        self._ranges: dict[str, list[tuple[str, float, float, float]]] = {}
        self._defaults: dict[str, dict[str, float]] = {}
        self._raw_bounds: dict[str, dict[str, tuple[float, float]]] = {}
        for m in self.db.messages:
            self._raw_bounds[m.name] = {s.name: _raw_bounds(s) for s in m.signals}
            # a signal not given is sent as 0, or its minimum when 0 is outside its range
            self._defaults[m.name] = {
                s.name: s.minimum
                if s.minimum is not None
                and s.maximum is not None
                and not s.minimum <= 0 <= s.maximum
                else 0
                for s in m.signals
            }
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
        msg = self.message(name)
        values = dict(self._defaults[name])
        values.update(signals)
        values["Crc"] = 0
        if not strict:
            bounds = self._raw_bounds[name]
            values = {n: _clip(v, *bounds[n]) for n, v in values.items()}
        try:
            data = bytearray(msg.encode(values, strict=strict, padding=False))
        except (cantools.database.EncodeError, KeyError, ValueError, OverflowError) as error:
            raise ValueError(f"cannot encode CAN message {name}: {error}") from error
        fid = self.frame_id(name, node)
        data[-1] = frame_crc(fid, bytes(data))
        return CanFrame(fid, bytes(data), False, bool(msg.is_fd))

    def decode(self, frame: CanFrame) -> DecodedFrame:
        """Decode ``frame``. Raises CanDecodeError (unknown id, bad length or CRC)."""
        if frame.is_extended_id:
            raise CanDecodeError(f"extended identifier 0x{frame.arbitration_id:x} not used")
        base = frame.arbitration_id & ~NODE_MASK
        msg = self._by_base.get(base)
        if msg is None:
            raise CanDecodeError(f"unknown CAN identifier 0x{frame.arbitration_id:03x}")
        if len(frame.data) != msg.length:
            raise CanDecodeError(f"{msg.name}: {len(frame.data)} data bytes, expected {msg.length}")
        if frame.data[-1] != frame_crc(frame.arbitration_id, frame.data):
            raise CanDecodeError(f"{msg.name}: CRC-8 mismatch")
        try:
            signals = msg.decode(frame.data, decode_choices=False, scaling=True)
        except (cantools.database.DecodeError, ValueError) as error:
            raise CanDecodeError(f"{msg.name}: {error}") from error
        return DecodedFrame(msg.name, frame.arbitration_id & NODE_MASK, dict(signals))  # type: ignore[arg-type]

    def out_of_range(self, name: str, signals: dict[str, float]) -> tuple[str, ...]:
        """Names of the signals of ``name`` outside their DBC ``[min|max]`` (or not finite).

        A tolerance of half a scale step admits the rounding of an in-range value.
        """
        bad = []
        for sig_name, lo, hi, tol in self._ranges[name]:
            v = signals.get(sig_name)
            if v is not None and not (lo - tol <= v <= hi + tol):  # NaN fails too
                bad.append(sig_name)
        return tuple(bad)


def _raw_bounds(signal: Any) -> tuple[float, float]:
    """Physical (low, high) that ``signal``'s bits can represent."""
    bits = signal.length
    if signal.is_signed:
        lo_raw, hi_raw = -(2 ** (bits - 1)), 2 ** (bits - 1) - 1
    else:
        lo_raw, hi_raw = 0, 2**bits - 1
    scale, offset = float(signal.scale), float(signal.offset)
    lo, hi = lo_raw * scale + offset, hi_raw * scale + offset
    return min(lo, hi), max(lo, hi)


def _clip(value: float, lo: float, hi: float) -> float:
    """``value`` clipped to [lo, hi] (NaN and +inf go to hi, -inf to lo)."""
    if not math.isfinite(value):
        return lo if value == -math.inf else hi
    return min(max(value, lo), hi)


@cache
def default_codec() -> CanCodec:
    """The codec of ``drivers/can/bolas.dbc`` (loaded once per process)."""
    return CanCodec()
