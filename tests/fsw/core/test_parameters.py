"""Parameter files: CRC-32 detects corruption, a bad file restores every default with an
event (never a crash), writes are atomic."""

from __future__ import annotations

import json
import os
import struct
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fsw.core.component import Component, Services
from fsw.core.parameter_service import ParameterService
from fsw.core.parameters import MAGIC, ParameterFileError, ParameterSpec, ParameterStore, crc32


class Gains(Component):
    NAME = "gains"
    ID = 0x42
    KP = ParameterSpec(1, 0.5, ge=0.0, le=10.0, units="N*m/rad")
    SAMPLES = ParameterSpec(2, 8, ge=1, le=64)
    ENABLED = ParameterSpec(3, True)


def _store() -> tuple[Services, ParameterStore]:
    services = Services.create()
    Gains(services)
    return services, services.parameters


def _changed_file() -> bytes:
    _, store = _store()
    store.set("gains.KP", 2.0)
    store.set("gains.SAMPLES", 16)
    store.set("gains.ENABLED", False)
    return store.encode()


def test_crc_is_the_standard_crc32() -> None:
    """crcmod's predefined 'crc-32' gives the standard check value 0xCBF43926 for
    b'123456789' (the CRC catalogue's check string)."""
    assert crc32(b"123456789") == 0xCBF43926


def test_round_trip(tmp_path: Path) -> None:
    """Saved values load back exactly; the write leaves no temporary file behind."""
    _services, store = _store()
    store.set("gains.KP", 2.0)
    store.set("gains.SAMPLES", 16)
    path = tmp_path / "p.params"
    store.save(path)
    assert os.listdir(tmp_path) == ["p.params"]
    store.reset()
    result = store.load(path)
    assert result.ok and store.get("gains.KP") == 2.0 and store.get("gains.SAMPLES") == 16


@settings(max_examples=200, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_any_one_to_three_bit_flips_are_detected(data: st.DataObject) -> None:
    """Flipping 1..3 bits anywhere in the file is always detected: CRC-32 has Hamming
    distance >= 4 for messages up to 91607 bits (Koopman, '32-bit cyclic redundancy codes
    for Internet applications', 2002), and header damage fails the size/magic checks."""
    blob = bytearray(_changed_file())
    bits = data.draw(st.sets(st.integers(0, 8 * len(blob) - 1), min_size=1, max_size=3))
    for b in bits:
        blob[b // 8] ^= 1 << (b % 8)
    _, store = _store()
    with pytest.raises(ParameterFileError):
        store.decode(bytes(blob))


@given(st.data())
def test_any_truncation_is_detected(data: st.DataObject) -> None:
    """Every proper prefix of a valid file is rejected (length checks and CRC)."""
    blob = _changed_file()
    n = data.draw(st.integers(0, len(blob) - 1))
    _, store = _store()
    with pytest.raises(ParameterFileError):
        store.decode(blob[:n])


def _framed(payload: bytes) -> bytes:
    body = struct.pack(">8sHI", MAGIC, 1, len(payload)) + payload
    return body + struct.pack(">I", crc32(body))


@pytest.mark.parametrize(
    ("payload", "reason"),
    [
        (b'{"gains.KP": 11.0}', "'gains.KP' = 11.0 is out of range [0, 10]"),
        (b'{"gains.SAMPLES": 2.5}', "expected an integer"),
        (b'{"gains.ENABLED": 1}', "expected a bool"),
        (b'{"gains.KP": NaN}', "expected a finite number"),
        (b'{"other.X": 1}', "unknown parameter 'other.X'"),
        (b"[1, 2]", "expected an object"),
        (b"\xff\xfe", "not UTF-8 JSON"),
    ],
)
def test_valid_crc_but_invalid_content_is_rejected(payload: bytes, reason: str) -> None:
    """A well-framed file with a bad value is still invalid, with the reason given."""
    _, store = _store()
    with pytest.raises(ParameterFileError, match=reason.replace("[", r"\[").replace("]", r"\]")):
        store.decode(_framed(payload))


@settings(max_examples=60, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.data())
def test_corrupt_file_restores_defaults_with_an_event(tmp_path: Path, data: st.DataObject) -> None:
    """Boot with a corrupted (bit flip or truncated) file: load never raises, every default
    is restored, a LOAD_FAILED warning says why."""
    blob = bytearray(_changed_file())
    if data.draw(st.booleans()):
        bit = data.draw(st.integers(0, 8 * len(blob) - 1))
        blob[bit // 8] ^= 1 << (bit % 8)
    else:
        blob = blob[: data.draw(st.integers(0, len(blob) - 1))]
    path = tmp_path / "bad.params"
    path.write_bytes(bytes(blob))
    services, store = _store()
    store.set("gains.KP", 9.0)  # a non-default value before the load
    svc = ParameterService(services, path)
    result = svc.load()
    assert not result.ok
    assert store.values() == {"gains.KP": 0.5, "gains.SAMPLES": 8, "gains.ENABLED": True}
    last = services.events.records()[-1]
    assert last.name == "LOAD_FAILED" and str(path) in last.text


def test_missing_parameter_keeps_default_and_set_checks_range(tmp_path: Path) -> None:
    """A valid file lacking a parameter loads, the missing one keeps its default (event);
    SET_PARAM out of range changes nothing and says why."""
    path = tmp_path / "p.params"
    path.write_bytes(_framed(json.dumps({"gains.KP": 3.0}).encode()))
    services, store = _store()
    svc = ParameterService(services, path)
    assert svc.load().ok and store.get("gains.KP") == 3.0 and store.get("gains.SAMPLES") == 8
    assert "params.MISSING" in services.events.names()
    with pytest.raises(ValueError, match=r"'gains.SAMPLES' = 65 is out of range \[1, 64\]"):
        store.set("gains.SAMPLES", 65)
    assert store.get("gains.SAMPLES") == 8


def test_save_is_atomic_when_the_rename_fails(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """If the final rename fails, the old file is intact and no temporary file remains."""
    path = tmp_path / "p.params"
    _, store = _store()
    store.save(path)
    before = path.read_bytes()
    store.set("gains.KP", 4.0)

    def fail(src: str, dst: str) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        store.save(path)
    assert path.read_bytes() == before and os.listdir(tmp_path) == ["p.params"]


def test_bad_declarations_are_refused() -> None:
    """A default outside its own range is a declaration error."""
    with pytest.raises(ValueError, match=r"= 11 is out of range \[0, 10\]"):
        ParameterSpec(1, 11, ge=0, le=10)


def test_component_param_follows_every_change(tmp_path: Path) -> None:
    """``Component.param`` (read through the store's live view) always gives what
    ``store.get`` gives: after ``set``, ``reset``, a good ``load`` and a bad one (defaults
    restored); an unknown parameter still raises the store's error, naming it."""
    services = Services.create()
    gains = Gains(services)
    store = services.parameters

    def agree() -> None:
        for spec, name in ((Gains.KP, "KP"), (Gains.SAMPLES, "SAMPLES"),
                           (Gains.ENABLED, "ENABLED")):  # fmt: skip
            assert gains.param(spec) == store.get(f"gains.{name}")
            assert type(gains.param(spec)) is type(store.get(f"gains.{name}"))

    agree()
    store.set("gains.KP", 2.0)
    store.set("gains.ENABLED", False)
    agree()
    assert gains.param(Gains.KP) == 2.0
    path = tmp_path / "p.params"
    store.save(path)
    store.reset()
    agree()
    assert gains.param(Gains.KP) == 0.5
    assert store.load(path).ok
    agree()
    assert gains.param(Gains.KP) == 2.0 and gains.param(Gains.ENABLED) is False
    path.write_bytes(b"garbage")
    assert not store.load(path).ok
    agree()
    assert gains.param(Gains.KP) == 0.5
    with pytest.raises(ValueError, match=r"gains\.NOPE"):
        gains.param(ParameterSpec(9, 1.0, name="NOPE"))
    view = store.live_values()
    with pytest.raises(TypeError):
        view["gains.KP"] = 3.0  # type: ignore[index]


@pytest.mark.parametrize(
    "payload",
    [
        b"[" * 100_000 + b"]" * 100_000,  # nesting deeper than the JSON parser's recursion
        b'{"gains.SAMPLES": ' + b"9" * 5000 + b"}",  # an integer past Python's digit limit
        b'{"gains.KP": 1e999}',  # inf
        b'{"gains.KP": NaN}',
        b'{"gains.KP": {"a": [1, 2]}}',
    ],
    ids=["deep-nesting", "huge-int", "inf", "nan", "object-value"],
)
def test_hostile_payload_with_a_valid_crc_never_stops_the_boot(tmp_path: Path, payload) -> None:
    """A parameter file whose CRC is right but whose content is hostile: load() restores
    the defaults and says why (the boot goes on, ParameterService turns it into an
    event); it never raises."""
    _, store = _store()
    store.set("gains.KP", 3.0)
    path = tmp_path / "p.bin"
    path.write_bytes(_framed(payload))
    result = store.load(path)
    assert not result.ok and str(path) in result.reason
    assert store.get("gains.KP") == 0.5  # defaults
