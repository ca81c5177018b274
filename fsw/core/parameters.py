"""Parameters: declared once (default, range, units), persisted to a CRC-protected file.

Components declare :class:`ParameterSpec` class attributes. The :class:`ParameterStore`
holds the current value of every declared parameter, validates every change against
the declared type and range, and saves/loads the whole set as one file:

======  =======  ==========================================================
offset  size     content
======  =======  ==========================================================
0       8        magic ``b"BOLASPRM"``
8       2        format version, big-endian u16 (= 1)
10      4        payload length N, big-endian u32
14      N        payload: UTF-8 JSON object ``{"component.NAME": value, ...}``
14+N    4        CRC-32 (crcmod predefined ``crc-32``) of bytes 0..14+N, big-endian
======  =======  ==========================================================

A file that is truncated, corrupt (CRC), malformed or holds an unknown parameter or a
value of the wrong type or out of range is rejected as a whole: :meth:`ParameterStore.load`
then restores every default and reports why; it never raises. A parameter missing from
an otherwise valid file keeps its default (a newer software version added it). Writes
are atomic: a temporary file in the same folder, fsync, then ``os.replace``.
"""

from __future__ import annotations

import json
import math
import os
import struct
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import crcmod.predefined

from fsw.core.commands import range_text

MAGIC = b"BOLASPRM"
VERSION = 1
_HEADER = struct.Struct(">8sHI")
_CRC = struct.Struct(">I")
crc32 = crcmod.predefined.mkCrcFun("crc-32")


@dataclass(frozen=True, slots=True)
class ParameterSpec:
    """Declaration of one parameter of a component.

    Args:
        local_id: id within the component, 1..255 (global id = component id * 256 + local).
        default: default value; its Python type (bool, int or float) is the parameter type.
        ge, le: inclusive range (None = unbounded); the default must lie inside.
        units: SI units ("" for counts and flags).
        description: what it sets.
    """

    local_id: int
    default: bool | int | float
    ge: float | None = None
    le: float | None = None
    units: str = ""
    description: str = ""
    name: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if not 1 <= self.local_id <= 255:
            raise ValueError(f"parameter local_id = {self.local_id!r}: expected 1..255")
        if not isinstance(self.default, bool | int | float):
            raise ValueError(f"parameter default {self.default!r}: expected bool, int or float")
        check_value(f"parameter (local id {self.local_id})", self, self.default)

    def __set_name__(self, owner: type, name: str) -> None:
        if not self.name:
            object.__setattr__(self, "name", name)

    @property
    def type_name(self) -> str:
        return {bool: "bool", int: "i64", float: "f64"}[type(self.default)]


def check_value(name: str, spec: ParameterSpec, value: Any) -> bool | int | float:
    """``value`` as the parameter's type, or ValueError naming name, value and range."""
    kind = type(spec.default)
    if kind is bool:
        if not isinstance(value, bool):
            raise ValueError(f"parameter '{name}' = {value!r}: expected a bool")
        return value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"parameter '{name}' = {value!r}: expected a number ({spec.type_name})")
    if kind is int:
        if isinstance(value, float):
            if not value.is_integer():
                raise ValueError(f"parameter '{name}' = {value!r}: expected an integer")
            value = int(value)
    else:
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"parameter '{name}' = {value!r}: expected a finite number")
    if (spec.ge is not None and value < spec.ge) or (spec.le is not None and value > spec.le):
        rng = range_text(spec.ge, spec.le)
        raise ValueError(
            f"parameter '{name}' = {value!r} is out of range {rng}"
            + (f" {spec.units}" if spec.units else "")
        )
    return value


class ParameterFileError(ValueError):
    """A parameter file that cannot be used (the message says why)."""


@dataclass(frozen=True, slots=True)
class LoadResult:
    """Outcome of :meth:`ParameterStore.load`: ``ok`` False means defaults were restored."""

    ok: bool
    reason: str
    missing: tuple[str, ...] = ()


class ParameterStore:
    """Current values of every registered parameter of one flight instance."""

    def __init__(self) -> None:
        self._specs: dict[str, ParameterSpec] = {}
        self._ids: dict[int, str] = {}
        self._values: dict[str, bool | int | float] = {}

    # ---------------------------------------------------------------- registry
    def register(self, param_id: int, name: str, spec: ParameterSpec) -> None:
        """Add a parameter at its default."""
        if param_id in self._ids:
            raise ValueError(
                f"parameter id 0x{param_id:04x} ({name}) already registered as "
                f"{self._ids[param_id]}"
            )
        self._ids[param_id] = name
        self._specs[name] = spec
        self._values[name] = spec.default

    def _name(self, key: int | str) -> str:
        name = self._ids.get(key) if isinstance(key, int) else key
        if name is None or name not in self._specs:
            raise ValueError(f"parameter {key!r}: no such parameter")
        return name

    def get(self, key: int | str) -> Any:
        """Current value of the parameter with global id or name ``key``."""
        return self._values[self._name(key)]

    def live_values(self) -> MappingProxyType[str, bool | int | float]:
        """Read-only live view ``{name: current value}`` of every registered parameter:
        every change (``set``, ``reset``, ``load``) shows in it at once, as the store
        updates its one value table in place. Lets a component read its parameters each
        frame without a lookup through ``get`` (``Component.param``)."""
        return MappingProxyType(self._values)

    def set(self, key: int | str, value: Any) -> bool | int | float:
        """Change one value after checking type and range; bad input changes nothing."""
        name = self._name(key)
        checked = check_value(name, self._specs[name], value)
        self._values[name] = checked
        return checked

    def reset(self) -> None:
        """Every parameter back to its default."""
        for name, spec in self._specs.items():
            self._values[name] = spec.default

    def values(self) -> dict[str, Any]:
        return dict(self._values)

    def specs(self) -> dict[str, ParameterSpec]:
        return dict(self._specs)

    # ---------------------------------------------------------------- file format
    def encode(self) -> bytes:
        """The current values as a parameter file (see module docstring)."""
        payload = json.dumps(self._values, sort_keys=True, separators=(",", ":")).encode()
        body = _HEADER.pack(MAGIC, VERSION, len(payload)) + payload
        return body + _CRC.pack(crc32(body))

    def decode(self, data: bytes) -> tuple[dict[str, Any], tuple[str, ...]]:
        """Checked values from a parameter file and the names it lacks; changes nothing.

        Raises:
            ParameterFileError: naming what is wrong (size, magic, version, CRC, JSON,
                unknown name, bad value).
        """
        need = _HEADER.size + _CRC.size
        if len(data) < need:
            raise ParameterFileError(
                f"file is {len(data)} bytes: shorter than the {need}-byte frame"
            )
        magic, version, length = _HEADER.unpack_from(data)
        if magic != MAGIC:
            raise ParameterFileError(f"magic {magic!r}: expected {MAGIC!r}")
        if version != VERSION:
            raise ParameterFileError(f"format version {version}: expected {VERSION}")
        if len(data) != need + length:
            raise ParameterFileError(
                f"file is {len(data)} bytes: header says {need + length} (payload {length})"
            )
        body = data[: _HEADER.size + length]
        (stored,) = _CRC.unpack_from(data, _HEADER.size + length)
        computed = crc32(body)
        if stored != computed:
            raise ParameterFileError(f"CRC-32 0x{stored:08x} != computed 0x{computed:08x}")
        try:
            values = json.loads(body[_HEADER.size :].decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as error:
            raise ParameterFileError(f"payload is not UTF-8 JSON: {error}") from None
        except (ValueError, RecursionError, MemoryError) as error:  # hostile but CRC-valid
            text = str(error)[:80]
            raise ParameterFileError(
                f"payload cannot be read ({type(error).__name__}: {text})"
            ) from None
        if not isinstance(values, dict):
            raise ParameterFileError(f"payload is a {type(values).__name__}: expected an object")
        checked = {}
        for name, value in values.items():
            spec = self._specs.get(name)
            if spec is None:
                raise ParameterFileError(f"unknown parameter '{name}'")
            try:
                checked[name] = check_value(name, spec, value)
            except ValueError as error:
                raise ParameterFileError(str(error)) from None
        missing = tuple(n for n in self._specs if n not in checked)
        return checked, missing

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the current values atomically (temp file in the same folder, then rename)."""
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        data = self.encode()
        fd, tmp = tempfile.mkstemp(prefix=target.name + ".", suffix=".tmp", dir=target.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, target)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        try:  # make the rename itself durable
            dir_fd = os.open(target.parent, os.O_RDONLY)
        except OSError:
            return
        try:
            os.fsync(dir_fd)
        except OSError:
            pass
        finally:
            os.close(dir_fd)

    def load(self, path: str | os.PathLike[str]) -> LoadResult:
        """Load a parameter file; on any problem restore every default. Never raises."""
        try:
            data = Path(path).read_bytes()
        except FileNotFoundError:
            self.reset()
            return LoadResult(False, f"no parameter file at {path}")
        except OSError as error:
            self.reset()
            return LoadResult(False, f"cannot read {path}: {error}")
        try:
            values, missing = self.decode(data)
        except ParameterFileError as error:
            self.reset()
            return LoadResult(False, f"{path}: {error}")
        except Exception as error:  # the boot goes on with defaults whatever the file holds
            self.reset()
            return LoadResult(False, f"{path}: unreadable ({type(error).__name__}: {error})")
        self.reset()
        self._values.update(values)
        return LoadResult(True, f"loaded {len(values)} parameters from {path}", missing)
