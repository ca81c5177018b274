"""Persistent anti-replay state of a module's telecommand link, safe across power loss.

What survives a restart (:class:`LinkState`): the key epoch (0 = the provisioned key, +1
per re-key), the key of epochs > 0 (hex; the provisioned key stays in its key file), and
the highest telecommand sequence number accepted under that key. An arm (TC[8,200])
never survives a boot: its window is measured on a clock that restarts, so every boot
starts disarmed.

Storage: two slot files ``<path>.0`` and ``<path>.1``, each one JSON record with a
monotone ``counter`` and a CRC-32C over the rest. A save writes the slot not holding the
newest record to a temporary file, fsyncs it, renames it over the slot (atomic on POSIX)
and fsyncs the folder, so a power cut or a kill -9 at any point leaves at least one whole
record — the newest or the one before, and the one before is only ever the state before
the command now being accepted, which therefore has not taken effect yet.

Loading never raises for bad content: :func:`load` returns the newest valid record, or
``None`` with the reasons when no slot holds one (missing, unreadable, corrupt, hostile
values). The acceptor then refuses every sequence number until the ground resynchronises
the link (``docs/link-keys.md``) — the safe default, since an unknown window cannot tell
an old command from a new one.
"""

from __future__ import annotations

import contextlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import crcmod.predefined

_CRC32C = crcmod.predefined.mkPredefinedCrcFun("crc-32c")
MAX_SEQUENCE = 2**64 - 1


@dataclass(frozen=True, slots=True)
class LinkState:
    """``key_epoch`` >= 0; ``key`` the current key when ``key_epoch`` > 0 (else None);
    ``highest`` the highest sequence number accepted under it (-1: none yet)."""

    key_epoch: int
    highest: int
    key: bytes | None = None


def _record(state: LinkState, counter: int) -> bytes:
    body = {
        "counter": counter,
        "key_epoch": state.key_epoch,
        "highest": state.highest,
        "key": None if state.key is None else state.key.hex(),
    }
    text = json.dumps(body, sort_keys=True, separators=(",", ":"))
    return json.dumps({"body": body, "crc": _CRC32C(text.encode())}).encode()


def _raw_record(data: dict[str, Any], counter: int) -> bytes:
    body = {"counter": counter, "data": data}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"))
    return json.dumps({"body": body, "crc": _CRC32C(text.encode())}).encode()


def _parse_raw(raw: bytes) -> tuple[int, dict[str, Any]]:
    try:
        outer = json.loads(raw)
        body = outer["body"]
        text = json.dumps(body, sort_keys=True, separators=(",", ":"))
        if _CRC32C(text.encode()) != outer["crc"]:
            raise ValueError("CRC-32C mismatch")
        counter, data = body["counter"], body["data"]
    except (KeyError, TypeError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"not a state record ({type(error).__name__}: {error})") from None
    if type(counter) is not int or counter < 0 or not isinstance(data, dict):
        raise ValueError(f"counter {counter!r} / data of type {type(data).__name__}")
    return counter, data


def _parse(raw: bytes) -> tuple[int, LinkState]:
    """(counter, state) of one slot's bytes; ValueError naming what is wrong."""
    try:
        outer = json.loads(raw)
        body = outer["body"]
        text = json.dumps(body, sort_keys=True, separators=(",", ":"))
        if _CRC32C(text.encode()) != outer["crc"]:
            raise ValueError("CRC-32C mismatch")
        counter, epoch, highest, key_hex = (
            body["counter"], body["key_epoch"], body["highest"], body["key"]
        )  # fmt: skip
    except (KeyError, TypeError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"not a link-state record ({type(error).__name__}: {error})") from None
    for name, value, low, high in (
        ("counter", counter, 0, 2**63),
        ("key_epoch", epoch, 0, 2**32),
        ("highest", highest, -1, MAX_SEQUENCE),
    ):
        if type(value) is not int or not low <= value <= high:
            raise ValueError(f"field {name} = {value!r} outside {low}..{high}")
    key = None
    if epoch > 0:
        if not isinstance(key_hex, str):
            raise ValueError(f"field key = {key_hex!r}: epoch {epoch} needs a key")
        try:
            key = bytes.fromhex(key_hex)
        except ValueError:
            raise ValueError("field key is not hex") from None
    return counter, LinkState(epoch, highest, key)


class JsonSlotStore:
    """Any small JSON object (a mapping) in the same two-slot, atomic, CRC-checked layout:
    ``load()`` → the newest valid mapping or None (never raises for bad content),
    ``save(data)`` durably (OSError if the storage refuses). Implements
    ``hal.packet_link.StateStore`` (the swarm's per-sender crosslink window)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self._store = LinkStateStore(path)
        self.problems = self._store.problems

    def load(self) -> dict[str, Any] | None:
        found = self._store.load_raw()
        self.problems = self._store.problems
        return found

    def save(self, data: dict[str, Any]) -> None:
        self._store.save_raw(dict(data))


class LinkStateStore:
    """The two-slot store at ``path`` (see module docstring)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self._counter = -1
        #: why the last :meth:`load` found no usable record (empty when it found one)
        self.problems: list[str] = []

    def _slot(self, i: int) -> Path:
        return self.path.with_name(f"{self.path.name}.{i}")

    def load(self) -> LinkState | None:
        """The newest valid record, or None (reasons in :attr:`problems`)."""
        return self._newest(_parse)

    def load_raw(self) -> dict[str, Any] | None:
        """The newest valid record of :meth:`save_raw`, or None."""
        return self._newest(_parse_raw)

    def _newest(self, parse: Any) -> Any:
        best: tuple[int, Any] | None = None
        self.problems = []
        for i in (0, 1):
            slot = self._slot(i)
            try:
                raw = slot.read_bytes()
            except FileNotFoundError:
                self.problems.append(f"{slot}: missing")
                continue
            except OSError as error:
                self.problems.append(f"{slot}: unreadable ({error.strerror})")
                continue
            try:
                counter, value = parse(raw)
            except ValueError as error:
                self.problems.append(f"{slot}: {error}")
                continue
            if best is None or counter > best[0]:
                best = (counter, value)
        if best is None:
            return None
        self._counter = best[0]
        self.problems = []
        return best[1]

    def save(self, state: LinkState) -> None:
        """Write ``state`` durably (OSError if the storage refuses: nothing is lost, the
        previous record stays whole)."""
        self._write(lambda counter: _record(state, counter))

    def save_raw(self, data: dict[str, Any]) -> None:
        """Write any JSON mapping durably (same slots and guarantees as :meth:`save`)."""
        self._write(lambda counter: _raw_record(data, counter))

    def _write(self, record: Any) -> None:
        counter = self._counter + 1
        slot = self._slot(counter % 2)
        tmp = slot.with_name(slot.name + ".tmp")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        try:
            os.write(fd, record(counter))
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, slot)
        with contextlib.suppress(OSError):  # not every file system can fsync a folder
            dfd = os.open(self.path.parent, os.O_RDONLY)
            try:
                os.fsync(dfd)
            finally:
                os.close(dfd)
        self._counter = counter
