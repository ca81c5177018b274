"""Multi-frame transfers: chunking, reassembly, CRC-32."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.errors import TransferError
from drivers.transfer import CRC32, Reassembler, TransferHeader, make_transfer

SETTINGS = settings(max_examples=60, derandomize=True, deadline=None)


def test_crc32_check_value() -> None:
    """CRC-32 (zlib/Ethernet) check value for b"123456789" is 0xCBF43926."""
    assert CRC32(b"123456789") == 0xCBF43926


@SETTINGS
@given(st.binary(min_size=0, max_size=3000), st.integers(1, 300), st.randoms())
def test_any_order_with_duplicates_reassembles(blob: bytes, size: int, rnd) -> None:
    """Chunks in any order, with duplicates, give back the blob; missing() is exact."""
    header, chunks = make_transfer(7, blob, size)
    r = Reassembler(header)
    order = list(range(len(chunks))) * 2
    rnd.shuffle(order)
    seen: set[int] = set()
    for i in order:
        r.add(i, chunks[i])
        seen.add(i)
        assert set(r.missing()) == set(range(len(chunks))) - seen
    assert r.assemble() == blob


@SETTINGS
@given(st.binary(min_size=2, max_size=1000), st.integers(1, 100), st.data())
def test_corrupted_chunk_fails_crc(blob: bytes, size: int, data: st.DataObject) -> None:
    """A chunk with a flipped bit makes assemble() raise TransferError (CRC-32 detects it)."""
    header, chunks = make_transfer(1, blob, size)
    i = data.draw(st.integers(0, len(chunks) - 1))
    bit = data.draw(st.integers(0, 8 * len(chunks[i]) - 1))
    bad = bytearray(chunks[i])
    bad[bit // 8] ^= 1 << (bit % 8)
    r = Reassembler(header)
    for j, c in enumerate(chunks):
        r.add(j, bytes(bad) if j == i else c)
    with pytest.raises(TransferError, match="CRC-32"):
        r.assemble()


def test_inconsistent_header_and_bad_chunks_are_typed_errors() -> None:
    """Wrong chunk count, index or size raise TransferError naming the value."""
    with pytest.raises(TransferError, match="n_chunks 3"):
        Reassembler(TransferHeader(1, 100, 50, 3, 0))
    r = Reassembler(TransferHeader(1, 100, 40, 3, 0))
    with pytest.raises(TransferError, match="index 3"):
        r.add(3, b"")
    with pytest.raises(TransferError, match="expected 20"):
        r.add(2, b"x" * 40)
    with pytest.raises(TransferError, match="incomplete"):
        r.assemble()
