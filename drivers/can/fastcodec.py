"""Per-message signal codecs compiled, at load time, from cantools' signal definitions.

Why: cantools stays the single source of truth for the layouts (the DBC file is parsed by
cantools and nothing here restates a layout), but its per-frame ``encode`` is general-purpose
pure Python (signal-value validation, bitstruct packing, multiplexer handling) and a driver
exchange makes two encodes and two decodes. Measured (process CPU time, loaded 2-core
development machine): strict encode of WHEEL_TLM 10.4 µs with cantools, 1.6 µs compiled;
IMU_TLM 12.0 → 2.1 µs; decode 2.3 → 0.9 µs and 2.7 → 1.2 µs. With the other changes
listed in ``benchmarks/drivers.md`` one IMU read through the in-memory rig went from
~60 µs to ~23 µs.

How: for each message whose signals are all little-endian (Intel), integer-valued (no
``SIG_VALTYPE_`` float), without multiplexing or value tables, a Python function is
generated whose body is one shift-and-mask per signal over the frame as one integer
(``int.from_bytes(data, "little")``: message bit *b* is bit *b* of that integer, which is
what the DBC start bit of a little-endian signal counts), with the scale and offset of the
signal's cantools conversion. The results are exactly cantools' own (same rounding:
``round((value - offset) / scale)`` with Python's round-half-even, ``raw * scale + offset``
on decoding, int for identity conversions, the same ``[min|max]`` check with cantools'
tolerance of 1e-6 × scale in strict mode); ``tests/drivers/test_can_fastcodec.py`` checks
this against cantools on every message with hypothesis. A message this does not support
falls back to cantools itself (``CantoolsMessageCodec``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Protocol

import cantools

INF = math.inf


class MessageCodec(Protocol):
    """Signal values ↔ data bytes of one message, CRC byte excluded."""

    name: str
    length: int

    def encode(self, signals: Mapping[str, Any], strict: bool) -> bytes:
        """The first ``length - 1`` data bytes (the last, the CRC, is the caller's).

        Signals not in ``signals`` take their default; ``Crc`` is ignored. ``strict``:
        values outside ``[min|max]`` raise ValueError; otherwise values are clipped to what
        the bits can hold. Raises ValueError / OverflowError / TypeError on bad values.
        """
        ...

    def decode(self, data: bytes) -> dict[str, Any]:
        """Physical values of every signal (``data`` has the message's length)."""
        ...


def raw_bounds(signal: Any) -> tuple[float, float]:
    """Physical (low, high) that ``signal``'s bits can represent."""
    bits = signal.length
    if signal.is_signed:
        lo_raw, hi_raw = -(2 ** (bits - 1)), 2 ** (bits - 1) - 1
    else:
        lo_raw, hi_raw = 0, 2**bits - 1
    scale, offset = float(signal.scale), float(signal.offset)
    lo, hi = lo_raw * scale + offset, hi_raw * scale + offset
    return min(lo, hi), max(lo, hi)


def clip(value: float, lo: float, hi: float) -> float:
    """``value`` clipped to [lo, hi] (NaN and +inf go to hi, -inf to lo)."""
    if not math.isfinite(value):
        return lo if value == -INF else hi
    return min(max(value, lo), hi)


def signal_defaults(message: Any) -> dict[str, float]:
    """Value of each signal when not given: 0, or its minimum when 0 is outside its range."""
    return {
        s.name: s.minimum
        if s.minimum is not None and s.maximum is not None and not s.minimum <= 0 <= s.maximum
        else 0
        for s in message.signals
    }


class CantoolsMessageCodec:
    """Fallback: cantools' own encode/decode (any message cantools supports)."""

    def __init__(self, message: Any) -> None:
        self.message = message
        self.name: str = message.name
        self.length: int = message.length
        self._defaults = signal_defaults(message)
        self._bounds = {s.name: raw_bounds(s) for s in message.signals}

    def encode(self, signals: Mapping[str, Any], strict: bool) -> bytes:
        """See ``MessageCodec.encode``."""
        values = dict(self._defaults)
        values.update(signals)
        values["Crc"] = 0
        if not strict:
            unknown = sorted(set(values) - set(self._bounds))
            if unknown:
                raise ValueError(f"unknown signal(s) {unknown}")
            values = {n: clip(v, *self._bounds[n]) for n, v in values.items()}
        try:
            data = self.message.encode(values, strict=strict, padding=False)
        except (cantools.database.EncodeError, KeyError) as error:
            raise ValueError(str(error)) from error
        return bytes(data[:-1])

    def decode(self, data: bytes) -> dict[str, Any]:
        """See ``MessageCodec.decode``."""
        return dict(self.message.decode(data, decode_choices=False, scaling=True))


def supports(message: Any) -> bool:
    """Whether ``compile_message`` handles ``message`` (else use the cantools fallback)."""
    conv = cantools.database.conversion
    if message.is_container or message.is_multiplexed():
        return False
    crc = [s for s in message.signals if s.name == "Crc"]
    if not crc or crc[0].start != 8 * (message.length - 1) or crc[0].length != 8:
        return False
    for s in message.signals:
        if s.byte_order != "little_endian" or s.is_float or s.choices or s.is_multiplexer:
            return False
        c = s.conversion
        if type(c) not in (conv.IdentityConversion, conv.LinearConversion):
            return False
        if s.name != "Crc" and s.start + s.length > 8 * (message.length - 1):
            return False
    return True


class CompiledMessageCodec:
    """Generated shift-and-mask codec of one message (see module docstring)."""

    def __init__(self, message: Any) -> None:
        if not supports(message):
            raise ValueError(f"message {message.name}: not supported by the compiled codec")
        self.message = message
        self.name: str = message.name
        self.length: int = message.length
        self.signal_names = tuple(s.name for s in message.signals)
        self.encode_source, self.decode_source = _sources(message)
        ns: dict[str, Any] = {
            "_from_bytes": int.from_bytes,
            "_clip": clip,
            "_range_error": _range_error,
            "_raw_error": _raw_error,
            "_unknown": _unknown,
            "_known": frozenset(self.signal_names),
            "_msg": message.name,
        }
        exec(compile(self.encode_source, f"<encode {message.name}>", "exec"), ns)
        exec(compile(self.decode_source, f"<decode {message.name}>", "exec"), ns)
        #: the generated functions themselves (what ``encode``/``decode`` call)
        self.encoder = ns["encode"]
        self.encode_strict = ns["encode_strict"]
        self.encode_lenient = ns["encode_lenient"]
        self.decoder = ns["decode"]

    def encode(self, signals: Mapping[str, Any], strict: bool) -> bytes:
        """See ``MessageCodec.encode``."""
        result: bytes = self.encoder(signals, strict)
        return result

    def decode(self, data: bytes) -> dict[str, Any]:
        """See ``MessageCodec.decode``."""
        result: dict[str, Any] = self.decoder(data)
        return result


def compile_message(message: Any) -> MessageCodec:
    """The compiled codec of ``message``, or cantools' when it is not supported."""
    if supports(message):
        return CompiledMessageCodec(message)
    return CantoolsMessageCodec(message)


def _range_error(msg: str, name: str, value: Any, lo: float, hi: float) -> ValueError:
    return ValueError(
        f'Expected signal "{name}" value within [{lo}|{hi}] in message "{msg}", but got {value}.'
    )


def _raw_error(msg: str, name: str, value: Any) -> ValueError:
    return ValueError(f'signal "{name}" value {value} does not fit its bits in message "{msg}"')


def _unknown(msg: str, known: frozenset[str], signals: Mapping[str, Any]) -> ValueError:
    return ValueError(f"unknown signal(s) {sorted(set(signals) - known)} in message {msg}")


def _sources(message: Any) -> tuple[str, str]:
    """Python source of ``encode(signals, strict)`` (with ``encode_strict(signals)`` and
    ``encode_lenient(signals)``, which it dispatches to) and ``decode(data)``."""
    conv = cantools.database.conversion
    defaults = signal_defaults(message)
    head = [
        "    if not _known.issuperset(signals):",
        "        raise _unknown(_msg, _known, signals)",
        "    get = signals.get",
        "    acc = 0",
    ]
    strict = ["def encode_strict(signals):", *head]
    lenient = ["def encode_lenient(signals):", *head]
    dec = ["def decode(data):", "    a = _from_bytes(data, 'little')"]
    out = []
    for i, s in enumerate(message.signals):
        c = s.conversion
        identity = type(c) is conv.IdentityConversion
        scale, offset = c.scale, c.offset
        mask = (1 << s.length) - 1
        raw_lo, raw_hi = (-(1 << (s.length - 1)), (1 << (s.length - 1)) - 1) if s.is_signed else (
            0, mask)  # fmt: skip
        lo_b, hi_b = raw_bounds(s)
        # cantools: round((v - offset) / scale); v - 0 is v exactly, so 0 is left out
        shifted = f"(v - {offset!r})" if offset else "v"
        to_raw = "round(v)" if identity else f"round({shifted} / {scale!r})"
        # decoding
        dec.append(f"    r{i} = (a >> {s.start}) & {mask}" if s.start else f"    r{i} = a & {mask}")
        if s.is_signed:
            dec.append(f"    if r{i} & {1 << (s.length - 1)}:")
            dec.append(f"        r{i} -= {1 << s.length}")
        value = f"r{i}" if identity else f"r{i} * {scale!r} + {offset!r}"
        out.append(f"{s.name!r}: {value}")
        if s.name == "Crc":
            continue
        place = f" << {s.start}" if s.start else ""
        get = f"    v = get({s.name!r}, {defaults[s.name]!r})"
        # strict: cantools' range check (tolerance 1e-6 × scale), and the bits must hold it
        strict.append(get)
        tol = abs(scale) * 1e-6
        error = f"raise _range_error(_msg, {s.name!r}, v, {s.minimum!r}, {s.maximum!r})"
        if s.minimum is not None:
            strict += [f"    if v < {s.minimum!r} - {tol!r}:", f"        {error}"]
        if s.maximum is not None:
            strict += [f"    if v > {s.maximum!r} + {tol!r}:", f"        {error}"]
        strict += [
            f"    r = {to_raw}",
            f"    if not {raw_lo} <= r <= {raw_hi}:",
            f"        raise _raw_error(_msg, {s.name!r}, v)",
            f"    acc |= (r & {mask}){place}",
        ]
        # lenient: clipped to what the bits hold (NaN and +inf to the top, -inf the bottom)
        lenient += [
            get,
            f"    if not {lo_b!r} <= v <= {hi_b!r}:",
            f"        v = _clip(v, {lo_b!r}, {hi_b!r})",
            f"    acc |= ({to_raw} & {mask}){place}",
        ]
    tail = f"    return acc.to_bytes({message.length - 1}, 'little')"
    strict.append(tail)
    lenient.append(tail)
    dispatch = [
        "def encode(signals, strict):",
        "    return encode_strict(signals) if strict else encode_lenient(signals)",
    ]
    dec.append("    return {" + ", ".join(out) + "}")
    source = "\n".join(strict + lenient + dispatch) + "\n"
    return source, "\n".join(dec) + "\n"
