"""Vision and radio message bodies: round trips, and arbitrary bytes raise only the
drivers' ProtocolError."""

from __future__ import annotations

import contextlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.errors import ProtocolError
from drivers.protocols import radio as rp
from drivers.protocols import vision as vp
from drivers.transfer import make_transfer

SETTINGS = settings(max_examples=80, derandomize=True, deadline=None)
DECODERS = [
    vp.decode_pose, vp.decode_start, vp.decode_chunk, vp.decode_get_chunks,
    rp.decode_status, rp.decode_control, rp.decode_beacon,
]  # fmt: skip


@SETTINGS
@given(st.sampled_from(DECODERS), st.binary(max_size=120))
def test_decoders_raise_only_protocol_errors(decode, body: bytes) -> None:
    """Any bytes: a decoded message or ProtocolError, never another exception (an
    exception of any other type fails the test)."""
    with contextlib.suppress(ProtocolError):
        decode(body)


def test_start_roundtrip_and_consistency_checks() -> None:
    """XFER_START round-trips; a depth transfer whose size disagrees with w×h is refused."""
    header, _ = make_transfer(3, bytes(2 * 8 * 6), 40)
    m = vp.StartMsg(header, vp.FRAME_DEPTH, 8, 6, 17, (1.0, 2.0, 3.0, 4.0))
    assert vp.decode_start(vp.encode_start(m)) == m
    bad = vp.StartMsg(header, vp.FRAME_DEPTH, 9, 6, 17, (1.0, 2.0, 3.0, 4.0))
    with pytest.raises(ProtocolError, match="9×6"):
        vp.decode_start(vp.encode_start(bad))


@SETTINGS
@given(st.integers(1, 40), st.integers(1, 30), st.data())
def test_depth_blob_roundtrip_mm(w: int, h: int, data: st.DataObject) -> None:
    """Depth in metres → u16 mm → metres: equal to 0.5 mm; no-return stays NaN."""
    vals = data.draw(st.lists(st.one_of(st.just(float("nan")), st.floats(0.001, 65.0)),
                              min_size=w * h, max_size=w * h))  # fmt: skip
    depth = np.array(vals).reshape(h, w)
    back = vp.blob_to_depth(vp.depth_to_blob(depth), w, h)
    assert np.array_equal(np.isnan(back), np.isnan(depth))
    ok = ~np.isnan(depth)
    assert np.all(np.abs(back[ok] - depth[ok]) <= 0.0005 + 1e-12)


def test_status_roundtrip() -> None:
    """STATUS round-trips at its resolution (0.1 dBm, 1 ms, 0.01 K)."""
    m = rp.StatusMsg(-97.3, -120.0, 27, True, 10.0, 5, 7, 295.12)
    assert rp.decode_status(rp.encode_status(m)) == m
