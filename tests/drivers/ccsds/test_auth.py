"""The module's telecommand acceptor: forged, replayed, re-ordered (outside the window),
cross-addressed and un-armed critical commands never execute.

References: RFC 2104 / FIPS 198-1 (HMAC, checked against the stdlib hmac), RFC 4303
§3.4.3 (sliding anti-replay window), CCSDS 355.0-B (SDLS authentication), and the
acceptor's contract in drivers/ccsds/auth.py.
"""

import hashlib
import hmac

import crcmod.predefined
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.ccsds import pus
from drivers.ccsds.auth import (
    Accepted,
    Rejected,
    RejectReason,
    ReplayWindow,
    TelecommandAcceptor,
    compute_tag,
)
from drivers.ccsds.packets import build_plain_tc, build_tc

K1, K2 = bytes(range(32)), bytes(range(1, 33))
INFLATE = 0x0501


def tc(seq, *, module=1, key=K1, spi=None, opcode=7, args=(), service=8, subtype=1, payload=None):
    if payload is None:
        payload = pus.encode_function(opcode, list(args))
    return build_tc(
        module,
        seq % 16384,
        service,
        subtype,
        payload,
        key=key,
        spi=module if spi is None else spi,
        sequence_number=seq,
    )


def arm(seq, opcode=INFLATE, args=()):
    return tc(seq, subtype=200, payload=pus.encode_arm(opcode, list(args)))


@pytest.fixture
def acceptor():
    return TelecommandAcceptor(
        1, K1, critical_opcodes=frozenset({INFLATE}), window=8, arm_window_s=10.0
    )


def test_tag_is_truncated_hmac_sha256():
    """compute_tag = first 16 B of HMAC-SHA256 (independent: hashlib + hmac directly)."""
    data = b"header and data"
    assert compute_tag(K1, data) == hmac.new(K1, data, hashlib.sha256).digest()[:16]


def test_valid_command_is_accepted_with_its_arguments(acceptor):
    result = acceptor.accept(tc(1, args=[("f32", 0.5)]), now_s=0.0)
    assert isinstance(result, Accepted)
    assert result.command == pus.FunctionCall(7, [("f32", 0.5)], b"\x09\x3f\x00\x00\x00")
    assert acceptor.counters_dict()["accepted"] == 1


def test_forged_command_wrong_key_never_executes(acceptor):
    result = acceptor.accept(tc(1, key=K2), 0.0)
    assert isinstance(result, Rejected) and result.reason == RejectReason.BAD_TAG
    assert acceptor.highest_sequence == -1  # a forgery does not move the window
    assert isinstance(acceptor.accept(tc(1), 0.0), Accepted)


def test_tampered_payload_fails_the_tag(acceptor):
    raw = bytearray(tc(1, args=[("u8", 1)]))
    raw[-2 - 16 - 1] ^= 0x01  # the argument byte; then fix the PUS CRC so only the MAC fails
    crc = crcmod.predefined.mkPredefinedCrcFun("crc-ccitt-false")(bytes(raw[:-2]))
    raw[-2:] = crc.to_bytes(2, "big")
    result = acceptor.accept(bytes(raw), 0.0)
    assert isinstance(result, Rejected) and result.reason == RejectReason.BAD_TAG


def test_replayed_command_never_executes_twice(acceptor):
    raw = tc(5)
    assert isinstance(acceptor.accept(raw, 0.0), Accepted)
    again = acceptor.accept(raw, 1.0)
    assert isinstance(again, Rejected) and again.reason == RejectReason.REPLAYED
    assert acceptor.counters[RejectReason.REPLAYED] == 1 and acceptor.accepted == 1


def test_reordering_inside_the_window_is_accepted_outside_is_stale(acceptor):
    """Window 8: after 20, 13..19 are each accepted once; 12 and below are STALE."""
    assert isinstance(acceptor.accept(tc(20), 0.0), Accepted)
    assert isinstance(acceptor.accept(tc(15), 0.0), Accepted)
    assert acceptor.accept(tc(15), 0.0).reason == RejectReason.REPLAYED
    assert isinstance(acceptor.accept(tc(13), 0.0), Accepted)
    assert acceptor.accept(tc(12), 0.0).reason == RejectReason.STALE
    assert acceptor.accept(tc(1), 0.0).reason == RejectReason.STALE


def test_cross_addressed_commands_never_execute(acceptor):
    """A command for module 2 (APID 2 with module 2's key, or SPI 2) is refused by module 1,
    and module 1's valid command re-addressed to APID 2 fails module 2's tag."""
    assert acceptor.accept(tc(1, module=2, key=K2), 0.0).reason == RejectReason.WRONG_DESTINATION
    assert acceptor.accept(tc(2, spi=2), 0.0).reason == RejectReason.WRONG_DESTINATION
    m2 = TelecommandAcceptor(2, K2)
    assert m2.accept(tc(3, module=2, key=K1), 0.0).reason == RejectReason.BAD_TAG
    assert acceptor.accepted == 0 and m2.accepted == 0


def test_critical_command_needs_arm_then_execute_within_window(acceptor):
    args = [("u8", 1)]
    assert acceptor.accept(tc(1, opcode=INFLATE, args=args), 0.0).reason == RejectReason.NOT_ARMED
    assert isinstance(acceptor.accept(arm(2, args=args), 100.0), Accepted)
    assert acceptor.armed_opcode == INFLATE
    assert isinstance(acceptor.accept(tc(3, opcode=INFLATE, args=args), 105.0), Accepted)
    # the arm is used up
    assert acceptor.accept(tc(4, opcode=INFLATE, args=args), 106.0).reason == (
        RejectReason.NOT_ARMED
    )
    # expired: executed 10.5 s after the arm, window 10 s
    acceptor.accept(arm(5, args=args), 200.0)
    assert acceptor.accept(tc(6, opcode=INFLATE, args=args), 210.5).reason == (
        RejectReason.ARM_EXPIRED
    )
    # armed with other arguments
    acceptor.accept(arm(7, args=[("u8", 0)]), 300.0)
    assert acceptor.accept(tc(8, opcode=INFLATE, args=args), 301.0).reason == (
        RejectReason.NOT_ARMED
    )


def test_critical_command_cannot_be_scheduled(acceptor):
    inner = build_plain_tc(1, 0, 8, 1, pus.encode_function(INFLATE))
    payload = pus.encode_schedule_insert([(50.0, inner)])
    result = acceptor.accept(tc(1, service=11, subtype=4, payload=payload), 0.0)
    assert result.reason == RejectReason.CRITICAL_IN_SCHEDULE


def test_unsupported_and_bad_payload_are_typed(acceptor):
    assert acceptor.accept(tc(1, service=3, subtype=5, payload=b""), 0).reason == (
        RejectReason.UNSUPPORTED
    )
    assert acceptor.accept(tc(2, service=17, subtype=1, payload=b"x"), 0).reason == (
        RejectReason.BAD_PAYLOAD
    )
    assert isinstance(acceptor.accept(tc(3, service=17, subtype=1, payload=b""), 0), Accepted)


@settings(deadline=None, max_examples=300)
@given(st.binary(max_size=120))
def test_random_bytes_are_rejected_as_malformed_or_bad(data):
    acceptor = TelecommandAcceptor(1, K1)
    result = acceptor.accept(data, 0.0)
    assert isinstance(result, Rejected)
    assert sum(acceptor.counters.values()) == 1


@settings(deadline=None, max_examples=300)
@given(st.integers(0, 2**40), st.binary(max_size=20), st.data())
def test_any_bit_flip_in_a_valid_command_never_executes(seq, arg, data):
    """Flip 1..16 adjacent bits anywhere: the PUS CRC, a header check or the MAC rejects it."""
    raw = bytearray(tc(seq, args=[("bytes", arg)]))
    bit = data.draw(st.integers(0, 8 * len(raw) - 1))
    for b in range(bit, min(bit + data.draw(st.integers(1, 16)), 8 * len(raw))):
        raw[b // 8] ^= 0x80 >> (b % 8)
    acceptor = TelecommandAcceptor(1, K1)
    assert isinstance(acceptor.accept(bytes(raw), 0.0), Rejected)
    assert acceptor.highest_sequence == -1


@settings(deadline=None)
@given(st.lists(st.integers(0, 200), max_size=60), st.integers(1, 32))
def test_replay_window_accepts_each_number_at_most_once(seqs, size):
    """Model check against a set: accepted iff unseen and within `size` of the max."""
    window, seen, highest = ReplayWindow(size), set(), -1
    for s in seqs:
        expected_ok = s not in seen and s > highest - size
        ok = window.check(s) is None
        assert ok == expected_ok
        if ok:
            window.commit(s)
            seen.add(s)
            highest = max(highest, s)


def test_acceptance_reports_carry_the_reason(acceptor):
    """TM[1,1] for an accepted TC; TM[1,2] with the reason's failure code for a rejected one
    (ECSS-E-ST-70-41C service 1); nothing for bytes without a request id."""
    from drivers.ccsds.auth import FAILURE_CODES
    from drivers.ccsds.packets import parse_tm
    from drivers.ccsds.source import TelemetrySource

    src = TelemetrySource(1)
    ok = pus.decode_tm_payload(parse_tm(src.acceptance(0.0, acceptor.accept(tc(1), 0.0))))
    assert ok.kind == pus.Verification.ACCEPTANCE_SUCCESS and ok.sequence_number == 1
    bad = acceptor.accept(tc(1), 0.0)
    rep = pus.decode_tm_payload(parse_tm(src.acceptance(0.0, bad)))
    assert rep.kind == pus.Verification.ACCEPTANCE_FAILURE
    assert rep.failure_code == FAILURE_CODES[RejectReason.REPLAYED]
    assert rep.failure_data == [("str", "replayed")]
    assert src.acceptance(0.0, acceptor.accept(b"junk", 0.0)) is None


@settings(deadline=None, max_examples=150)
@given(
    st.lists(
        st.tuples(
            st.integers(1, 80),  # sequence number (replays and re-orders happen naturally)
            st.sampled_from(["ok", "forged", "other_module", "other_spi"]),
        ),
        max_size=40,
    )
)
def test_acceptor_executes_exactly_the_authentic_fresh_commands(ops):
    """Model check: a command executes iff it is authentic, addressed to this module, and
    its sequence number is unseen and within the window of the highest accepted one;
    everything else is rejected with the matching reason and leaves no trace."""
    acceptor = TelecommandAcceptor(1, K1, window=8)
    seen, highest = set(), -1
    for seq, kind in ops:
        raw = {
            "ok": lambda s: tc(s),
            "forged": lambda s: tc(s, key=K2),
            "other_module": lambda s: tc(s, module=2, key=K2),
            "other_spi": lambda s: tc(s, spi=3),
        }[kind](seq)
        result = acceptor.accept(raw, 0.0)
        fresh = seq not in seen and seq > highest - 8
        if kind == "ok" and fresh:
            assert isinstance(result, Accepted)
            seen.add(seq)
            highest = max(highest, seq)
        else:
            assert isinstance(result, Rejected)
            expected = {
                "forged": RejectReason.BAD_TAG,
                "other_module": RejectReason.WRONG_DESTINATION,
                "other_spi": RejectReason.WRONG_DESTINATION,
            }.get(kind)
            if expected is None:
                expected = RejectReason.STALE if seq <= highest - 8 else RejectReason.REPLAYED
            assert result.reason == expected
    assert acceptor.accepted == len(seen)
    assert acceptor.highest_sequence == highest
