"""CCSDS/PUS packets and KISS frames: round trips, and fuzzing of every decoder.

References: CCSDS 133.0-B-2 (Space Packet), ECSS-E-ST-70-41C (PUS-C), KISS (KA9Q/K3MC),
and the CRC property that a CRC-16 detects every single-bit error and every burst of
length <= 16 — so no flipped frame may decode to a packet other than the one sent.
"""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from spacepackets.ecss.tm import PusTm

from drivers.ccsds import pus
from drivers.ccsds.errors import DecodeError, DecodeReason
from drivers.ccsds.framing import FEND, FESC, KissDeframer, decode_frame, encode_frame
from drivers.ccsds.packets import build_plain_tc, build_tc, build_tm, parse_tc, parse_tm

KEY = bytes(range(32))

tm_args = st.tuples(
    st.integers(1, 3),
    st.integers(0, 2**14 - 1),
    st.integers(0, 10**6).map(lambda ms: ms / 1000.0),
    st.binary(max_size=80),
)


@settings(deadline=None)
@given(tm_args)
def test_tm_round_trip(args):
    apid, seq, t_s, data = args
    tm = parse_tm(build_tm(apid, seq, 3, 25, t_s, data, message_counter=seq))
    assert (tm.apid, tm.seq_count, tm.service, tm.subtype, tm.t_s, tm.source_data) == (
        apid,
        seq,
        3,
        25,
        t_s,
        data,
    )


def test_tm_is_what_spacepackets_reads():
    """Our TM bytes parse with spacepackets' own PusTm.unpack (independent reader)."""
    raw = build_tm(2, 77, 5, 3, 12.5, b"\x00\x07")
    ref = PusTm.unpack(raw, timestamp_len=7)
    assert (ref.apid, ref.seq_count, ref.service, ref.message_subtype) == (2, 77, 5, 3)
    assert ref.source_data == b"\x00\x07"


@settings(deadline=None)
@given(
    st.integers(1, 3), st.integers(0, 2**14 - 1), st.integers(0, 2**64 - 1), st.binary(max_size=60)
)
def test_tc_round_trip(apid, seq, sec_seq, payload):
    raw = build_tc(apid, seq, 8, 1, payload, key=KEY, spi=apid, sequence_number=sec_seq)
    tc = parse_tc(raw)
    assert (tc.apid, tc.seq_count, tc.spi, tc.sequence_number, tc.payload) == (
        apid,
        seq,
        apid,
        sec_seq,
        payload,
    )
    assert tc.signed + tc.mac + raw[-2:] == raw


@settings(deadline=None, max_examples=300)
@given(st.binary(max_size=120))
def test_random_bytes_never_raise_anything_but_decode_error(data):
    """Every packet decoder, fed random bytes, returns a packet or raises DecodeError."""
    for decode in (parse_tm, parse_tc, lambda b: parse_tc(b, authenticated=False)):
        try:
            decode(data)
        except DecodeError as error:
            assert isinstance(error.reason, DecodeReason)


def _flip(raw: bytes, bit: int, burst: int = 1) -> bytes:
    out = bytearray(raw)
    for b in range(bit, min(bit + burst, 8 * len(raw))):
        out[b // 8] ^= 0x80 >> (b % 8)
    return bytes(out)


@settings(deadline=None, max_examples=300)
@given(tm_args, st.data())
def test_bit_flipped_tm_is_a_decode_error(args, data):
    """A single-bit error or a burst <= 16 bits anywhere in a TM is always detected
    (PUS CRC-16/CCITT-FALSE; or a header check fires first)."""
    apid, seq, t_s, payload = args
    raw = build_tm(apid, seq, 3, 25, t_s, payload)
    bit = data.draw(st.integers(0, 8 * len(raw) - 1))
    burst = data.draw(st.integers(1, 16))
    with pytest.raises(DecodeError):
        parse_tm(_flip(raw, bit, burst))


@settings(deadline=None)
@given(tm_args, st.data())
def test_truncated_or_extended_tm_is_a_decode_error(args, data):
    raw = build_tm(*args[:2], 3, 25, *args[2:])
    cut = data.draw(st.integers(0, len(raw) - 1))
    with pytest.raises(DecodeError):
        parse_tm(raw[:cut])
    with pytest.raises(DecodeError) as info:
        parse_tm(raw + b"\x00")
    assert info.value.reason == DecodeReason.TRAILING_BYTES


@settings(deadline=None)
@given(st.binary(min_size=1, max_size=200), st.integers(0, 7))
def test_kiss_round_trip_and_no_fend_inside(packet, port):
    frame = encode_frame(packet, port)
    assert FEND not in frame[1:-1]
    assert decode_frame(frame) == (port, packet)


def test_kiss_escapes_and_fcs_reference():
    """KISS escapes C0 → DB DC and DB → DB DD (after the flag and the 2-byte length);
    the frame is byte-identical to what the UHF radio driver writes (drivers.kiss)."""
    from drivers import kiss

    frame = encode_frame(bytes((FEND, FESC)))
    assert frame[1:4] == bytes((0x80, 0, 2)) and frame[4:8] == bytes((FESC, 0xDC, FESC, 0xDD))
    assert frame == kiss.encode(bytes((FEND, FESC)), kiss.KissCommand.DATA, crc=True)
    assert kiss.KissDecoder(require_crc=True).feed(frame)[0].data == bytes((FEND, FESC))


@settings(deadline=None, max_examples=300)
@given(st.binary(min_size=1, max_size=80), st.data())
def test_bit_flipped_frames_never_yield_a_wrong_packet(packet, data):
    """Flip a bit or a burst <= 16 bits in a KISS frame: the deframer yields the original
    packet or DecodeErrors (counted), never a different packet and never an exception."""
    frame = encode_frame(packet)
    bit = data.draw(st.integers(8, 8 * (len(frame) - 1) - 1))  # inside the FENDs
    burst = data.draw(st.integers(1, 16))
    flipped = _flip(frame, bit, burst)
    deframer = KissDeframer()
    out = list(deframer.feed(flipped))
    packets = [p for p in out if isinstance(p, bytes)]
    errors = [e for e in out if isinstance(e, DecodeError)]
    assert all(p == packet for p in packets)
    assert deframer.counters.total_errors == len(errors)


@settings(deadline=None, max_examples=300)
@given(st.binary(max_size=300), st.lists(st.integers(1, 40), max_size=10))
def test_deframer_on_random_stream_in_random_chunks(stream, chunks):
    """Random bytes in any chunking: only bytes or DecodeError come out; counters agree."""
    deframer = KissDeframer()
    out, pos = [], 0
    for size in [*chunks, len(stream)]:
        out += list(deframer.feed(stream[pos : pos + size]))
        pos += size
    assert all(isinstance(o, bytes | DecodeError) for o in out)
    n_ok = sum(isinstance(o, bytes) for o in out)
    assert deframer.counters.ok == n_ok
    assert deframer.counters.total_errors == len(out) - n_ok


def test_stream_of_frames_resynchronises_after_garbage():
    good = [build_tm(1, i, 17, 2, float(i)) for i in range(3)]
    stream = b"\x01\x02garbage" + b"".join(encode_frame(p) for p in good[:2])
    stream += bytes((FEND, 0x00, 0x55, FEND)) + encode_frame(good[2])
    deframer = KissDeframer()
    out = list(deframer.feed(stream))
    assert [o for o in out if isinstance(o, bytes)] == good
    assert deframer.counters.as_dict()["bad_frame"] == 1  # a data frame without SMACK CRC


# ---------------------------------------------------------------- PUS payloads
def test_service_payload_round_trips():
    """Each TM/TC service payload decodes to what was encoded (layout in drivers/ccsds/pus.py)."""
    rid = bytes(4)
    cases = [
        (1, 1, pus.encode_verification(pus.Verification.ACCEPTANCE_SUCCESS, rid, 9)),
        (
            1,
            8,
            pus.encode_verification(pus.Verification.COMPLETION_FAILURE, rid, 9, 3, [("str", "x")]),
        ),
        (3, 25, pus.encode_housekeeping(0xC4, [(1, "f64", 1.25), (2, "i8", -3)])),
        (5, 4, pus.encode_event(12, [("u16", 5)])),
        (17, 2, b""),
        (3, 25, pus.encode_structure(4, 0b01, [("f64", 1.25), ("i8", 0)])),
    ]
    decoded = [pus.decode_tm_payload(parse_tm(build_tm(1, 0, s, t, 0.0, d))) for s, t, d in cases]
    assert decoded[1].failure_code == 3 and decoded[1].failure_data == [("str", "x")]
    assert decoded[2].samples == [(1, "f64", 1.25), (2, "i8", -3)]
    assert decoded[3] == pus.EventReport(pus.Severity.HIGH, 12, b"\x00\x05")
    assert pus.decode_event_args(decoded[3], ["u16"]) == [5]
    assert decoded[5] == pus.StructureReport(4, 0b01, bytes.fromhex("3ff4000000000000") + b"\0")
    assert pus.decode_structure(decoded[5], ["f64", "i8"]) == [1.25, 0]
    inner = build_plain_tc(1, 0, 8, 1, pus.encode_function(3))
    ins = pus.decode_tc_payload(11, 4, pus.encode_schedule_insert([(60.0, inner)]))
    assert ins.activities[0].release_t_s == 60.0 and ins.activities[0].tc.raw == inner


@settings(deadline=None, max_examples=300)
@given(
    st.sampled_from([(1, 1), (1, 2), (1, 8), (3, 25), (5, 1), (17, 2), (9, 9)]),
    st.binary(max_size=40),
)
def test_random_tm_payloads_decode_or_raise_decode_error(kind, data):
    tm = parse_tm(build_tm(1, 0, *kind, 0.0, data))
    try:
        pus.decode_tm_payload(tm)
    except DecodeError as error:
        assert isinstance(error.reason, DecodeReason)


@settings(deadline=None, max_examples=300)
@given(st.sampled_from([*sorted(pus.TC_KINDS), (3, 1)]), st.binary(max_size=60))
def test_random_tc_payloads_decode_or_raise_decode_error(kind, data):
    try:
        pus.decode_tc_payload(*kind, data)
    except DecodeError as error:
        assert isinstance(error.reason, DecodeReason)


@settings(deadline=None, max_examples=200)
@given(
    st.lists(st.binary(min_size=1, max_size=40), max_size=5),
    st.binary(max_size=20),
    st.lists(st.integers(1, 30), max_size=12),
)
def test_chunking_does_not_change_what_the_deframer_yields(packets, noise, chunks):
    """Feeding a stream in arbitrary chunks gives the same items as feeding it at once."""
    stream = noise + b"".join(encode_frame(p) for p in packets) + noise
    whole = [str(o) for o in KissDeframer().feed(stream)]
    deframer, pieces, pos = KissDeframer(), [], 0
    for size in [*chunks, len(stream)]:
        pieces += [str(o) for o in deframer.feed(stream[pos : pos + size])]
        pos += size
    assert pieces == whole
    assert [o for o in KissDeframer().feed(b"".join(encode_frame(p) for p in packets))] == packets
