"""Anti-replay state across restarts, power loss and corrupt storage; resync; re-key; keys."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.ccsds import pus
from drivers.ccsds.auth import (
    SEQUENCE_WARN_AT,
    Accepted,
    Rejected,
    RejectReason,
    TelecommandAcceptor,
    check_key_strength,
    unwrap_key,
    wrap_key,
)
from drivers.ccsds.keys import parse_key_hex
from drivers.ccsds.link_state import LinkState, LinkStateStore
from drivers.ccsds.packets import build_tc, module_apid

ROOT = Path(__file__).resolve().parents[3]
KEY = bytes(range(32))
NEW_KEY = bytes(range(100, 132))
RESYNC, REKEY, INFLATE = 0x2302, 0x2303, 0x2602


def tc(seq: int, opcode: int = 0x0201, args=(), key: bytes = KEY, subtype: int = 1) -> bytes:
    payload = (
        pus.encode_arm(opcode, list(args))
        if subtype == pus.ARM_FUNCTION
        else pus.encode_function(opcode, list(args))
    )
    return build_tc(module_apid(1), seq % 16384, 8, subtype, payload, key=key, spi=1,
                    sequence_number=seq)  # fmt: skip


def acceptor(path: Path, **kw) -> TelecommandAcceptor:
    return TelecommandAcceptor(
        1, KEY, store=LinkStateStore(path), resync_opcode=RESYNC, rekey_opcode=REKEY, **kw
    )


def seeded(path: Path, highest: int = 0) -> TelecommandAcceptor:
    LinkStateStore(path).save(LinkState(0, highest))
    return acceptor(path)


def test_restart_refuses_everything_accepted_before(tmp_path: Path) -> None:
    """Accept 1..40 (one out of order), restart on the same storage: all 40 refused, even
    those inside the old window; the next new number is accepted."""
    a = seeded(tmp_path / "s")
    seqs = [*range(1, 20), 25, *range(20, 25), *range(26, 41)]
    assert all(isinstance(a.accept(tc(s), 0.0), Accepted) for s in seqs)
    b = acceptor(tmp_path / "s")
    results = [b.accept(tc(s), 0.0) for s in seqs]
    assert all(isinstance(r, Rejected) for r in results)
    assert {r.reason for r in results if isinstance(r, Rejected)} <= {
        RejectReason.REPLAYED, RejectReason.STALE
    }  # fmt: skip
    assert isinstance(b.accept(tc(41), 0.0), Accepted)
    assert ("state_restored", {"key_epoch": 0, "highest": 40}) in b.notices


def test_an_arm_never_survives_a_boot(tmp_path: Path) -> None:
    """Arm INFLATE, restart: a fresh INFLATE (new sequence number) is NOT_ARMED."""
    a = acceptor(tmp_path / "s", critical_opcodes=frozenset({INFLATE}))
    a.store.save(LinkState(0, 0))  # type: ignore[union-attr]
    a = acceptor(tmp_path / "s", critical_opcodes=frozenset({INFLATE}))
    assert isinstance(a.accept(tc(1, INFLATE, subtype=pus.ARM_FUNCTION), 0.0), Accepted)
    b = acceptor(tmp_path / "s", critical_opcodes=frozenset({INFLATE}))
    r = b.accept(tc(2, INFLATE), 1.0)
    assert isinstance(r, Rejected) and r.reason is RejectReason.NOT_ARMED


@pytest.mark.parametrize(
    "damage",
    [
        lambda p: None,  # never written: first boot of a fresh storage
        lambda p: [p.with_name(f"{p.name}.{i}").write_bytes(b"\x00garbage") for i in (0, 1)],
        lambda p: [p.with_name(f"{p.name}.{i}").write_text('{"body": 1}') for i in (0, 1)],
        lambda p: [
            p.with_name(f"{p.name}.{i}").write_text(
                json.dumps({"body": {"counter": 1, "highest": -5}, "crc": 0})
            )
            for i in (0, 1)
        ],
        lambda p: [p.with_name(f"{p.name}.{i}").mkdir() for i in (0, 1)],  # unreadable
    ],
    ids=["missing", "garbage", "wrong-shape", "bad-crc", "unreadable"],
)
def test_lost_state_boots_locked_and_only_the_nonce_resync_opens_it(tmp_path: Path, damage) -> None:
    """No usable record: the acceptor boots (never raises), refuses every command, even
    authentic new ones and old resyncs, until the resync with this boot's nonce."""
    path = tmp_path / "s"
    damage(path)
    a = acceptor(path)
    assert a.locked and a.notices[0][0] == "resync_required"
    nonce = a.resync_nonce
    assert nonce is not None
    for seq in (1, 5, 2**40):
        r = a.accept(tc(seq), 0.0)
        assert isinstance(r, Rejected) and r.reason is RejectReason.RESYNC_REQUIRED
    wrong = a.accept(tc(7, RESYNC, [("i64", (nonce + 1) % 2**63)]), 0.0)
    assert isinstance(wrong, Rejected) and a.locked
    if damage.__name__ == "<lambda>" and (path.with_name("s.0")).is_dir():
        return  # storage unusable: stays locked (the resync cannot be stored either)
    ok = a.accept(tc(1000, RESYNC, [("i64", nonce)]), 0.0)
    assert isinstance(ok, Accepted) and not a.locked
    assert isinstance(a.accept(tc(999), 0.0), Rejected)  # below the resync point
    assert isinstance(a.accept(tc(1001), 0.0), Accepted)
    b = acceptor(path)  # the resync itself persisted
    assert not b.locked and isinstance(b.accept(tc(1001), 0.0), Rejected)
    assert isinstance(b.accept(tc(1000, RESYNC, [("i64", nonce)]), 0.0), Rejected)


def test_storage_that_refuses_writes_refuses_the_command(tmp_path: Path) -> None:
    """A save that fails (read-only storage) → STATE_NOT_SAVED, the command is not given
    out; the state before stays whole."""
    a = seeded(tmp_path / "s", 3)
    a.store.path = tmp_path / "nope" / "x" / "s"  # type: ignore[union-attr]
    (tmp_path / "nope").write_text("a file where a folder should be")
    r = a.accept(tc(4), 0.0)
    assert isinstance(r, Rejected) and r.reason is RejectReason.STATE_NOT_SAVED
    assert LinkStateStore(tmp_path / "s").load() == LinkState(0, 3)


def _run_child(state: Path, packets: Path, log: Path, kill_at: int) -> int:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run(
        [sys.executable, "-m", "tests.drivers.ccsds.kill_child", str(state), str(packets),
         str(log), str(kill_at)],
        cwd=ROOT, env=env, capture_output=True, timeout=120,
    )  # fmt: skip
    return proc.returncode


def test_kill_9_at_every_write_point_never_reopens_an_old_number(tmp_path: Path) -> None:
    """A process accepts 3 commands (one out of order) and is SIGKILLed before its k-th
    storage operation, for every k. Each time the next boot on that storage succeeds and
    refuses every number the killed process had accepted (had let take effect); the
    numbers it never reached are still taken above the last one it reached (one below it
    may be refused: it never took effect, the ground sends it again under a new number)."""
    seqs = [2, 1, 3]
    packets = tmp_path / "packets.json"
    packets.write_text(json.dumps([tc(s).hex() for s in seqs]))
    ops_per_save = 4  # write, fsync, rename, folder fsync
    points = 0
    for kill_at in range(1, ops_per_save * len(seqs) + 2):
        state, log = tmp_path / f"s{kill_at}", tmp_path / f"log{kill_at}"
        LinkStateStore(state).save(LinkState(0, 0))
        rc = _run_child(state, packets, log, kill_at)
        killed = rc == -9
        assert killed == (kill_at <= ops_per_save * len(seqs)), (kill_at, rc)
        accepted = [int(line.split()[1]) for line in log.read_text().splitlines()[1:]]
        assert len(accepted) == min(len(seqs), (kill_at - 1) // ops_per_save)
        after = acceptor(state)  # the next boot: never raises, never locked here
        assert not after.locked
        again = [s for s in seqs if isinstance(after.accept(tc(s), 0.0), Accepted)]
        assert not set(again) & set(accepted), (kill_at, accepted, again)
        reached = seqs[: len(accepted) + 1] if killed else seqs
        assert {s for s in seqs if s > max(reached)} <= set(again)  # new ones still work
        points += 1
    assert points == 13


def test_rekey_switches_keys_resets_the_window_and_survives_a_restart(tmp_path: Path) -> None:
    a = seeded(tmp_path / "s", 10)
    a.critical_opcodes = frozenset({REKEY})
    wrapped = wrap_key(KEY, NEW_KEY)
    assert NEW_KEY.hex() not in wrapped  # never in clear on the link
    arm = tc(11, REKEY, [("str", wrapped)], subtype=pus.ARM_FUNCTION)
    unarmed = a.accept(tc(12, REKEY, [("str", wrapped)]), 0.0)
    assert isinstance(unarmed, Rejected) and unarmed.reason is RejectReason.NOT_ARMED
    assert isinstance(a.accept(arm, 0.0), Accepted)
    r = a.accept(tc(13, REKEY, [("str", wrapped)]), 1.0)
    assert isinstance(r, Accepted) and a.key == NEW_KEY and a.key_epoch == 1
    assert isinstance(a.accept(tc(14), 1.0), Rejected)  # old key: bad tag
    assert isinstance(a.accept(tc(1, key=NEW_KEY), 1.0), Accepted)  # window reset
    b = acceptor(tmp_path / "s")
    assert b.key == NEW_KEY and b.key_epoch == 1
    assert isinstance(b.accept(tc(1, key=NEW_KEY), 1.0), Rejected)
    assert isinstance(b.accept(tc(2, key=NEW_KEY), 1.0), Accepted)


def test_rekey_refuses_a_key_wrapped_under_another_key_or_weak(tmp_path: Path) -> None:
    a = seeded(tmp_path / "s")
    for text in (wrap_key(NEW_KEY, bytes(range(50, 82))), "zz", ""):
        r = a.accept(tc(a.highest_sequence + 1, REKEY, [("str", text)]), 0.0)
        assert isinstance(r, Rejected) and r.reason is RejectReason.BAD_PAYLOAD
    assert a.key == KEY and a.key_epoch == 0
    with pytest.raises(ValueError, match="distinct"):
        wrap_key(KEY, bytes(32))


def test_sequence_warning_long_before_exhaustion(tmp_path: Path) -> None:
    a = seeded(tmp_path / "s")
    assert isinstance(a.accept(tc(SEQUENCE_WARN_AT - 1), 0.0), Accepted)
    assert not [n for n in a.notices if n[0] == "sequence_warning"]
    assert isinstance(a.accept(tc(SEQUENCE_WARN_AT), 0.0), Accepted)
    assert [n for n in a.notices if n[0] == "sequence_warning"]


@pytest.mark.parametrize(
    ("key", "why"),
    [
        (bytes(32), "distinct"),
        (b"\xaa" * 32, "distinct"),
        (bytes(range(16)), "shorter"),
        (bytes(range(31)), "shorter"),
        (bytes(range(8)) * 4, "pattern"),
        (bytes(range(16)) * 2, "pattern"),
    ],
)
def test_weak_keys_are_refused_everywhere(key: bytes, why: str) -> None:
    with pytest.raises(ValueError, match=why):
        check_key_strength(key)
    with pytest.raises(ValueError, match=why):
        parse_key_hex(key.hex(), "BOLAS_KEY_1")
    with pytest.raises(ValueError, match=why):
        TelecommandAcceptor(1, key)


@settings(max_examples=100, deadline=None)
@given(st.binary(min_size=32, max_size=32))
def test_wrap_unwrap_round_trip_for_any_strong_key(new: bytes) -> None:
    try:
        check_key_strength(new)
    except ValueError:
        return
    assert unwrap_key(KEY, wrap_key(KEY, new)) == new


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300))
def test_state_loader_never_raises_on_hostile_bytes(raw: bytes) -> None:
    """Any slot content: load() returns a valid state or None, never raises."""
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "s"
        p.with_name("s.0").write_bytes(raw)
        state = LinkStateStore(p).load()
        assert state is None or state.highest >= -1
