"""Wire time of UART bytes and CAN frames (``sim.bench.timing``).

References: 8N1 = 10 bit times per byte; Davis et al. 2007 eq. (2) for the worst-case
classic frame (55 bits empty, 135 bits with 8 bytes); and an independent bit-level
construction of a real classic CAN frame (ISO 11898-1: SOF, 11-bit id, RTR, IDE, r0,
DLC, data, CRC-15 poly 0x4599 over SOF..data, stuff bit after five equal bits from SOF
to the end of the CRC, then delimiters, ACK, EOF, intermission): its exact length must lie
between the unstuffed length and the worst-case estimate.
"""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.bench.timing import (
    FD_SIZES,
    can_frame_time_s,
    classic_frame_bits,
    fd_frame_bits,
    serial_byte_time_s,
)


def _bits(value: int, n: int) -> list[int]:
    return [(value >> (n - 1 - i)) & 1 for i in range(n)]


def _crc15(bits: list[int]) -> int:
    crc = 0
    for b in bits:
        nxt = b ^ ((crc >> 14) & 1)
        crc = (crc << 1) & 0x7FFF
        if nxt:
            crc ^= 0x4599
    return crc


def exact_classic_bits(can_id: int, data: bytes) -> int:
    """Length in bits of the real frame (stuffing counted exactly), intermission included."""
    body = [0, *_bits(can_id, 11), 0, 0, 0, *_bits(len(data), 4)]
    for byte in data:
        body += _bits(byte, 8)
    body += _bits(_crc15(body), 15)
    stuffed, run, last = 0, 0, None
    for b in body:
        run = run + 1 if b == last else 1
        last = b
        if run == 5:  # insert the complement; it starts a new run
            stuffed += 1
            last, run = 1 - b, 1
    return len(body) + stuffed + 1 + 1 + 1 + 7 + 3


def test_davis_values() -> None:
    """Worst-case lengths of Davis et al. 2007: 55 bits (0 bytes), 135 bits (8 bytes)."""
    assert classic_frame_bits(0) == 55
    assert classic_frame_bits(8) == 135
    assert classic_frame_bits(8, extended_id=True) == 160


@given(st.integers(0, 0x7FF), st.binary(min_size=0, max_size=8))
def test_estimate_bounds_the_exact_frame(can_id: int, data: bytes) -> None:
    """Unstuffed length ≤ exact stuffed length ≤ the worst-case estimate."""
    exact = exact_classic_bits(can_id, data)
    assert 47 + 8 * len(data) <= exact <= classic_frame_bits(len(data))


def test_all_zero_frame_is_heavily_stuffed() -> None:
    """An all-zero frame with id 0 stuffs often: the exact count comes near the bound."""
    exact = exact_classic_bits(0, bytes(8))
    assert exact > 47 + 64 + 15
    assert exact <= classic_frame_bits(8)


def test_fd_frame() -> None:
    """CAN FD 32-byte frame (IMU_TLM), hand count: nominal 17 + 4 stuff + 12 = 33 bits;
    data phase 1 + 4 + 256 + 4 + 21 + 7 + 65 = 358 bits; at 1 / 5 Mbit/s = 104.6 µs."""
    assert fd_frame_bits(32) == (33, 358)
    t = can_frame_time_s(32, 1_000_000, fd=True, data_bitrate=5_000_000)
    assert t == pytest.approx(33e-6 + 358 / 5e6)
    slow = can_frame_time_s(32, 1_000_000, fd=True, data_bitrate=5_000_000, bitrate_switch=False)
    assert slow == pytest.approx(391e-6)


@given(st.sampled_from(FD_SIZES[1:]))
def test_fd_longer_with_more_data(n: int) -> None:
    """More payload never takes less bus time; BRS never makes a frame slower."""
    prev = FD_SIZES[FD_SIZES.index(n) - 1]
    a = can_frame_time_s(prev, 1_000_000, fd=True, data_bitrate=5_000_000)
    b = can_frame_time_s(n, 1_000_000, fd=True, data_bitrate=5_000_000)
    assert b > a
    assert b <= can_frame_time_s(n, 1_000_000, fd=True, bitrate_switch=False)


def test_serial_byte_time() -> None:
    """8N1: 10 bits per byte: 115200 bit/s → 86.8 µs per byte."""
    assert serial_byte_time_s(115200) == pytest.approx(10 / 115200)


@given(st.integers(max_value=0) | st.integers(9, 100))
def test_bad_sizes_rejected(n: int) -> None:
    """Bad sizes and rates raise ValueError naming the value."""
    with pytest.raises(ValueError, match="n_bytes"):
        classic_frame_bits(n if n != 0 else -1)
    with pytest.raises(ValueError, match="baudrate"):
        serial_byte_time_s(min(n, 0))
    with pytest.raises(ValueError, match="bitrate"):
        can_frame_time_s(8, min(n, 0))
