"""Time a frame occupies its wire.

UART, 8N1: 1 start + 8 data + 1 stop bit = 10 bit times per byte.

CAN (ISO 11898-1:2015 field lengths), classic frame with an 11-bit identifier and ``s``
data bytes: the worst-case length with bit stuffing of Davis, Burns, Bril, Lukkien,
"Controller Area Network (CAN) schedulability analysis: refuted, revisited and revised",
Real-Time Systems 35 (2007), eq. (2): ``g + 8s + 13 + floor((g + 8s - 1) / 4)`` bits with
``g = 34`` (standard id; 54 for a 29-bit id) — 55 bits for an empty frame, 135 for 8 bytes.

CAN FD (ISO 11898-1:2015 §10): arbitration phase at the nominal rate (SOF, id, RRS, IDE,
FDF, res, BRS = 17 bits for an 11-bit id, + dynamic stuffing ≤ floor(16 / 4)), data phase
at the data rate when bit-rate switching (ESI, DLC, data, 4-bit stuff count + parity,
CRC-17 for ≤ 16 bytes or CRC-21, one fixed stuff bit per 4 CRC-field bits, + dynamic
stuffing ≤ floor((5 + 8s - 1) / 4)), then CRC delimiter, ACK, ACK delimiter, EOF and the
3-bit intermission at the nominal rate (12 bits). A worst-case estimate, like the classic
one: the real frame is never longer.
"""

from __future__ import annotations

SERIAL_BITS_PER_BYTE = 10  # 8N1

#: the CAN FD payload sizes (DLC 0..15)
FD_SIZES = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)


def serial_byte_time_s(baudrate: int) -> float:
    """Seconds one 8N1 byte occupies a UART line at ``baudrate`` bit/s."""
    if not baudrate > 0:
        raise ValueError(f"baudrate = {baudrate!r}: expected > 0 bit/s")
    return SERIAL_BITS_PER_BYTE / baudrate


def classic_frame_bits(n_bytes: int, extended_id: bool = False) -> int:
    """Worst-case bits (stuffing included, intermission included) of a classic CAN data
    frame with ``n_bytes`` (0..8) of data (Davis et al. 2007, eq. 2)."""
    if not 0 <= n_bytes <= 8:
        raise ValueError(f"n_bytes = {n_bytes!r}: expected 0..8 for a classic CAN frame")
    g = 54 if extended_id else 34
    return g + 8 * n_bytes + 13 + (g + 8 * n_bytes - 1) // 4


def fd_frame_bits(n_bytes: int, extended_id: bool = False) -> tuple[int, int]:
    """``(nominal-rate bits, data-rate bits)`` of a CAN FD frame with ``n_bytes`` of data
    (one of :data:`FD_SIZES`), worst-case stuffing (see module docstring)."""
    if n_bytes not in FD_SIZES:
        raise ValueError(f"n_bytes = {n_bytes!r}: expected a CAN FD size {FD_SIZES}")
    # SOF, id, RRS, IDE, FDF, res, BRS (+ SRR and the 18-bit extension for a 29-bit id)
    arb = 17 + (19 if extended_id else 0)
    arb += (arb - 1) // 4
    crc = 17 if n_bytes <= 16 else 21
    data = 1 + 4 + 8 * n_bytes + 4 + crc + (4 + crc + 3) // 4
    data += (5 + 8 * n_bytes - 1) // 4
    return arb + 12, data


def can_frame_time_s(
    n_bytes: int,
    bitrate: int,
    *,
    fd: bool = False,
    data_bitrate: int | None = None,
    bitrate_switch: bool = True,
    extended_id: bool = False,
) -> float:
    """Seconds a frame occupies the bus (worst-case stuffing): classic at ``bitrate``;
    FD with the data phase at ``data_bitrate`` when ``bitrate_switch`` (else nominal)."""
    if not bitrate > 0:
        raise ValueError(f"bitrate = {bitrate!r}: expected > 0 bit/s")
    if not fd:
        return classic_frame_bits(n_bytes, extended_id) / bitrate
    nominal, data = fd_frame_bits(n_bytes, extended_id)
    rate = data_bitrate if (bitrate_switch and data_bitrate) else bitrate
    if not rate > 0:
        raise ValueError(f"data_bitrate = {data_bitrate!r}: expected > 0 bit/s")
    return nominal / bitrate + data / rate
