"""``build_tm``'s header template gives the bytes spacepackets builds, for any packet.

Reference: the independent library itself: ``spacepackets.ecss.tm.PusTm(...).pack()``
with a ``CdsShortTimestamp`` (spacepackets 0.32) is the expected output, byte for byte;
``build_tm`` only reuses a header spacepackets built once per (APID, service, subtype,
destination) and writes the varying fields into a copy. Bad input is refused as before.
"""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from spacepackets.ccsds.time import CdsShortTimestamp
from spacepackets.ecss.tm import PusTm

from drivers.ccsds.packets import build_tm, parse_tm
from drivers.ccsds.timecode import EPOCH_DAYS, MAX_T_S, MS_PER_DAY


def _library(apid, seq, service, subtype, t_s, data, counter, dest):
    days, ms = divmod(round(t_s * 1000.0), MS_PER_DAY)
    stamp = CdsShortTimestamp(EPOCH_DAYS + days, ms, init_dt_unix_stamp=False).pack()
    return bytes(
        PusTm(
            service=service,
            message_subtype=subtype,
            timestamp=stamp,
            source_data=data,
            apid=apid,
            seq_count=seq,
            message_counter=counter,
            destination_id=dest,
        ).pack()
    )


@settings(max_examples=300, deadline=None)
@given(
    apid=st.integers(0, 2047),
    seq=st.integers(0, 2**14 - 1),
    service=st.integers(0, 255),
    subtype=st.integers(0, 255),
    t_s=st.one_of(st.floats(0.0, MAX_T_S), st.floats(0.0, 1e5), st.sampled_from([0.0, MAX_T_S])),
    data=st.binary(max_size=300),
    counter=st.integers(0, 2**16 - 1),
    dest=st.integers(0, 2**16 - 1),
)
def test_build_tm_equals_spacepackets(apid, seq, service, subtype, t_s, data, counter, dest):
    """Same bytes as ``PusTm.pack`` (twice: the second call uses the cached template)."""
    expected = _library(apid, seq, service, subtype, t_s, data, counter, dest)
    for _ in range(2):
        got = build_tm(apid, seq, service, subtype, t_s, data, message_counter=counter,
                       dest_id=dest)  # fmt: skip
        assert got == expected
    if apid <= 2046:
        tm = parse_tm(got)  # and it parses back through spacepackets (CRC included)
        assert (tm.apid, tm.seq_count, tm.service, tm.subtype) == (apid, seq, service, subtype)
        assert (tm.message_counter, tm.dest_id, tm.source_data) == (counter, dest, data)


def test_build_tm_large_packet_through_library():
    """A source field too long for the 16-bit length goes to the library, which refuses."""
    with pytest.raises((ValueError, OverflowError)):
        build_tm(1, 0, 3, 25, 1.0, bytes(70000))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"apid": 2048}, "apid"),
        ({"seq_count": -1}, "seq_count"),
        ({"service": 256}, "service"),
        ({"t_s": -1.0}, "t_s"),
        ({"t_s": float("nan")}, "t_s"),
    ],
)
def test_build_tm_refuses_bad_fields(kwargs, field):
    """Out-of-range fields raise ValueError naming the field (nothing cached is used)."""
    args = {"apid": 1, "seq_count": 0, "service": 3, "subtype": 25, "t_s": 1.0, **kwargs}
    with pytest.raises(ValueError, match=field):
        build_tm(**args)
