"""``bolas ground rekey`` and ``bolas ground resync`` end to end, against the module's real
acceptor (``drivers.ccsds.auth``, with its persisted state and the flight's link opcodes).

Facts: a locked module (no link state) takes the RESYNC that ``resync --archive`` builds
from the nonce of its archived ``LINK_RESYNC_REQUIRED`` event; ``rekey --arm`` writes the
new key (0600, atomically) and arms, ``rekey`` sends the wrapped key under the old key
(the same argument as the arm), the module switches keys; ``rekey --install`` refuses
without the module's ``LINK_REKEYED`` in the archive, then replaces the key file and
restarts the module's sequence numbers, and the next command under the new key is
accepted; bad input exits 2 naming what was wrong."""

from __future__ import annotations

import contextlib
import io
import json
import os
import stat
from pathlib import Path
from typing import Any

import pytest

from bolas.cli import main
from drivers.ccsds.auth import Accepted, Rejected, RejectReason, TelecommandAcceptor
from drivers.ccsds.framing import KissDeframer, encode_frame
from drivers.ccsds.keys import generate_key, read_key_file, write_key_file
from drivers.ccsds.link_state import LinkStateStore
from drivers.ccsds.pus import Severity
from drivers.ccsds.source import TelemetrySource
from fsw.apps.comms import link_opcodes
from fsw.core.housekeeping import event_wire_args
from fsw.flight import critical_opcodes


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, Any, str]:
    code = main([*argv, "--json"])
    out = capsys.readouterr()
    return code, (json.loads(out.out) if out.out.strip() else None), out.err


@pytest.fixture
def ground(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    keys = tmp_path / "keys"
    keys.mkdir(mode=0o700)
    write_key_file(keys / "module_1.key", generate_key())
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["fsw", "dictionary", "--json"]) == 0
    dictionary = json.loads(buf.getvalue())
    (tmp_path / "dictionary.json").write_text(buf.getvalue())
    monkeypatch.setenv("BOLAS_KEY_DIR", str(keys))
    monkeypatch.setenv("BOLAS_DICTIONARY", str(tmp_path / "dictionary.json"))
    monkeypatch.setenv("BOLAS_GROUND_STATE", str(tmp_path / "seq.json"))
    for name in [k for k in os.environ if k.startswith("BOLAS_KEY_")]:
        if name != "BOLAS_KEY_DIR":
            monkeypatch.delenv(name)
    return {"keys": keys, "dictionary": dictionary, "tmp": tmp_path}


def _acceptor(key: bytes, state: Path) -> TelecommandAcceptor:
    resync, rekey = link_opcodes()
    return TelecommandAcceptor(
        1, key, critical_opcodes(), store=LinkStateStore(str(state)),
        resync_opcode=resync, rekey_opcode=rekey,
    )  # fmt: skip


def _uplinked(path: Path) -> list[bytes]:
    """Every packet written to a ``file:`` link, in order (the file is then emptied)."""
    packets = [p for p in KissDeframer().feed(path.read_bytes()) if isinstance(p, bytes)]
    path.write_bytes(b"")
    return packets


def _archive_event(
    g: dict[str, Any], name: str, details: dict[str, Any], t_s: float, capsys: Any
) -> Path:
    """The module's event ``name`` downlinked and ingested (``bolas ground ingest``)."""
    event = next(e for e in g["dictionary"]["events"] if e["name"] == name)
    args = event_wire_args(event["fields"], event["arg_types"], details, event["format"])
    down = g["tmp"] / f"down_{t_s:g}.bin"
    down.write_bytes(encode_frame(TelemetrySource(1).event(t_s, event["id"], args, Severity.LOW)))
    archive = g["tmp"] / "archive.sqlite"
    assert main(["ground", "ingest", str(down), "--module", "1", "--archive", str(archive),
                 "--rx-t", str(t_s)]) == 0  # fmt: skip
    capsys.readouterr()
    return archive


def test_resync_from_the_archived_nonce_unlocks_the_module(
    ground: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    key = read_key_file(ground["keys"] / "module_1.key")
    acc = _acceptor(key, ground["tmp"] / "state")
    assert acc.locked and acc.resync_nonce is not None
    ((kind, details),) = acc.notices
    assert kind == "resync_required"
    archive = _archive_event(ground, "comms.LINK_RESYNC_REQUIRED", details, 5.0, capsys)
    link = ground["tmp"] / "up.bin"
    code, res, err = _run(capsys, "ground", "resync", "1", "--archive", str(archive),
                          "--link", f"file:{link}")  # fmt: skip
    assert code == 0, err
    assert res["nonce"] == acc.resync_nonce and res["command"] == "comms.RESYNC"
    (packet,) = _uplinked(link)
    assert isinstance(acc.accept(packet, 6.0), Accepted) and not acc.locked
    assert acc.highest_sequence == res["sequence_number"]
    # a wrong nonce (a recorded resync of another boot) leaves a locked module locked
    other = _acceptor(key, ground["tmp"] / "state2")
    assert other.resync_nonce != acc.resync_nonce
    result = other.accept(packet, 6.0)
    assert isinstance(result, Rejected) and result.reason is RejectReason.RESYNC_REQUIRED


def test_rekey_arm_send_install_then_the_new_key_commands(
    ground: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    keys, tmp = ground["keys"], ground["tmp"]
    old = read_key_file(keys / "module_1.key")
    acc = TelecommandAcceptor(1, old, critical_opcodes(), rekey_opcode=link_opcodes()[1])
    new_path, link = tmp / "next" / "module_1.key.new", tmp / "up.bin"
    new_path.parent.mkdir(mode=0o700)
    code, res, err = _run(capsys, "ground", "rekey", "1", "--new-key", str(new_path),
                          "--link", f"file:{link}")  # fmt: skip
    assert code == 2 and "--arm" in err and not new_path.exists()  # arm first
    code, res, err = _run(capsys, "ground", "rekey", "1", "--new-key", str(new_path), "--arm",
                          "--link", f"file:{link}")  # fmt: skip
    assert code == 0 and res["kind"] == "arm" and res["new_key_written"], err
    assert stat.S_IMODE(new_path.stat().st_mode) == 0o600
    new = read_key_file(new_path)
    assert new != old and not list(new_path.parent.glob(".*.tmp"))
    code, res2, err = _run(capsys, "ground", "rekey", "1", "--new-key", str(new_path),
                           "--link", f"file:{link}")  # fmt: skip
    assert code == 0 and res2["kind"] == "function" and res2["args"] == res["args"], err
    arm, rekey = _uplinked(link)
    assert isinstance(acc.accept(arm, 1.0), Accepted)
    assert isinstance(acc.accept(rekey, 2.0), Accepted)
    assert acc.key == new and acc.key_epoch == 1
    # install: refused until the module's LINK_REKEYED is archived
    empty = _archive_event(ground, "comms.LINK_RESYNCED", {"sequence": 1}, 1.0, capsys)
    code, _, err = _run(capsys, "ground", "rekey", "1", "--new-key", str(new_path), "--install",
                        "--archive", str(empty))  # fmt: skip
    assert code == 2 and "LINK_REKEYED" in err
    assert read_key_file(keys / "module_1.key") == old
    archive = _archive_event(ground, "comms.LINK_REKEYED", {"key_epoch": 1}, 3.0, capsys)
    code, res, err = _run(capsys, "ground", "rekey", "1", "--new-key", str(new_path), "--install",
                          "--archive", str(archive))  # fmt: skip
    assert code == 0 and res["installed"] == str(keys / "module_1.key"), err
    assert read_key_file(keys / "module_1.key") == new and not new_path.exists()
    assert stat.S_IMODE((keys / "module_1.key").stat().st_mode) == 0o600
    code, res, err = _run(capsys, "ground", "send", "1", "cmd.NOOP", "--link", f"file:{link}")
    assert code == 0 and res["sequence_number"] == 1, err
    (noop,) = _uplinked(link)
    assert isinstance(acc.accept(noop, 4.0), Accepted)
    # the recorded re-key cannot be replayed under the new key
    assert isinstance(acc.accept(rekey, 5.0), Rejected)


def test_rekey_and_resync_bad_input_exit_2(
    ground: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    tmp, current = ground["tmp"], str(ground["keys"] / "module_1.key")
    weak = tmp / "weak.key"
    weak.write_text("00" * 32 + "\n")
    weak.chmod(0o600)
    good = write_key_file(tmp / "good.key", generate_key())
    cases = [
        (["rekey", "1", "--new-key", current, "--arm", "--dry-run"], "current key file"),
        (["rekey", "1", "--new-key", str(weak), "--arm", "--dry-run"], "distinct"),
        (["rekey", "1", "--new-key", str(tmp / "n.key"), "--arm", "--install"], "one step"),
        (["rekey", "1", "--new-key", str(tmp / "n.key"), "--arm"], "--link"),
        (["rekey", "1", "--new-key", str(tmp / "n.key"), "--install"], "n.key"),
        (["rekey", "1", "--new-key", str(good), "--install"], "--archive"),
        (["resync", "1", "--dry-run"], "--nonce"),
        (["resync", "1", "--dry-run", "--nonce", "-4"], "-4"),
        (["resync", "1", "--dry-run", "--archive", str(tmp / "none.sqlite")], "none.sqlite"),
        (["resync", "1", "--dry-run", "--nonce", "x"], "x"),
    ]
    for argv, needle in cases:
        try:
            code, _, err = _run(capsys, "ground", *argv)
        except SystemExit as exit_:
            code, err = int(exit_.code or 0), capsys.readouterr().err
        assert code == 2 and needle in err and "Traceback" not in err, (argv, err)
    assert not (tmp / "n.key").exists()
