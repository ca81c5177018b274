"""The DBC file and its cantools codec (node addressing, counter, CRC-8, ranges)."""

from __future__ import annotations

import cantools
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.can.codec import CRC8, DBC_PATH, default_codec, frame_crc
from drivers.errors import CanDecodeError
from hal.transport import CanFrame

SETTINGS = settings(max_examples=100, derandomize=True, deadline=None)
CODEC = default_codec()
NAMES = sorted(m.name for m in CODEC.db.messages if not m.frame_id & 0xF)  # base messages


def test_crc8_check_value() -> None:
    """CRC-8 (poly 0x07, SMBus) check value for b"123456789" is 0xF4 (CRC catalogue)."""
    assert CRC8(b"123456789") == 0xF4


def test_dbc_loads_in_cantools_and_marks_the_fd_message() -> None:
    """The DBC parses with cantools on its own; IMU_TLM is CAN FD with 32 bytes."""
    db = cantools.database.load_file(str(DBC_PATH))
    imu = db.get_message_by_name("IMU_TLM")
    assert imu.is_fd and imu.length == 32
    assert all(not m.is_fd for m in db.messages if m.name != "IMU_TLM")


@pytest.mark.parametrize("name", NAMES)
def test_every_message_roundtrips_for_every_node(name: str) -> None:
    """Mid-range values of every signal encode and decode back (within half a scale step)
    for nodes 0 and 15; the identifier carries the node in its low 4 bits."""
    msg = CODEC.message(name)
    values = {
        s.name: round(((s.minimum + s.maximum) / 2 - s.offset) / s.scale) * s.scale + s.offset
        for s in msg.signals
        if s.name != "Crc"
    }
    for node in (0, 15):
        frame = CODEC.encode(name, node, values)
        assert frame.arbitration_id == msg.frame_id + node
        assert frame.is_fd == msg.is_fd
        d = CODEC.decode(frame)
        assert (d.name, d.node) == (name, node)
        for k, v in values.items():
            assert d.signals[k] == pytest.approx(v, abs=abs(msg.get_signal_by_name(k).scale))
        assert CODEC.out_of_range(name, d.signals) == ()


def test_out_of_range_values_are_flagged() -> None:
    """A value beyond the DBC [min|max] (device side, strict=False) is flagged by name."""
    frame = CODEC.encode(
        "EPS_BATT", 0, {"Voltage": 12.0, "Soc": 50, "Temperature": 293.15}, strict=False
    )
    assert CODEC.out_of_range("EPS_BATT", CODEC.decode(frame).signals) == ("Voltage",)
    with pytest.raises(ValueError, match="Voltage"):
        CODEC.encode("EPS_BATT", 0, {"Voltage": 12.0})


def test_unknown_name_and_bad_node_name_the_value() -> None:
    """Bad arguments give errors that name them."""
    with pytest.raises(ValueError, match="'NOPE'"):
        CODEC.encode("NOPE", 0, {})
    with pytest.raises(ValueError, match="node 16"):
        CODEC.encode("IMU_REQ", 16, {})


@pytest.mark.parametrize("name", NAMES)
def test_every_single_bit_flip_is_detected(name: str) -> None:
    """Flipping any one bit of the data or identifier never decodes (CRC-8 over id + data
    detects all single-bit errors)."""
    frame = CODEC.encode(name, 1, {"Counter": 5})
    for bit in range(8 * len(frame.data)):
        data = bytearray(frame.data)
        data[bit // 8] ^= 1 << (bit % 8)
        with pytest.raises(CanDecodeError):
            CODEC.decode(CanFrame(frame.arbitration_id, bytes(data), is_fd=frame.is_fd))
    for bit in range(11):
        with pytest.raises(CanDecodeError):
            CODEC.decode(CanFrame(frame.arbitration_id ^ (1 << bit), frame.data))


@SETTINGS
@given(
    st.integers(0, 0x7FF),
    st.binary(max_size=64),
    st.booleans(),
    st.booleans(),
)
def test_random_frames_decode_only_to_consistent_messages(
    arb_id: int, data: bytes, extended: bool, fd: bool
) -> None:
    """Arbitrary frames raise only CanDecodeError; anything that decodes is exactly what the
    codec would have sent for those signals (re-encoding reproduces the frame)."""
    frame = CanFrame(arb_id, data, is_extended_id=extended, is_fd=fd)
    try:
        d = CODEC.decode(frame)
    except CanDecodeError:
        return
    again = CODEC.encode(d.name, d.node, d.signals, strict=False)
    assert again.data == data and again.arbitration_id == arb_id
    assert frame_crc(arb_id, data) == data[-1]


@SETTINGS
@given(st.sampled_from(NAMES), st.integers(0, 15), st.data())
def test_truncated_or_padded_frames_are_rejected(name: str, node: int, data: st.DataObject) -> None:
    """A frame of the wrong length for its message raises CanDecodeError."""
    frame = CODEC.encode(name, node, {})
    n = data.draw(st.integers(0, 64).filter(lambda k: k != len(frame.data)))
    bad = (frame.data + bytes(64))[:n]
    with pytest.raises(CanDecodeError, match="data bytes"):
        CODEC.decode(CanFrame(frame.arbitration_id, bad))


def test_dbc_node_instances_must_repeat_their_base_layout(tmp_path) -> None:
    """The DBC lists wheel nodes 1 and 2 as messages of their own; an instance whose
    layout differs from node 0's is refused by name."""
    from drivers.can.codec import CanCodec

    db = cantools.database.load_file(str(DBC_PATH))
    assert {m.frame_id for m in db.messages} >= {0x101, 0x102, 0x111, 0x112, 0x121, 0x122}
    text = DBC_PATH.read_text().replace(
        "BO_ 257 WHEEL_CMD_1: 8 OBC\n SG_ Mode : 0|2@1+",
        "BO_ 257 WHEEL_CMD_1: 8 OBC\n SG_ Mode : 0|3@1+",
    )
    bad = tmp_path / "bad.dbc"
    bad.write_text(text)
    with pytest.raises(ValueError, match="WHEEL_CMD_1"):
        CanCodec(bad)
