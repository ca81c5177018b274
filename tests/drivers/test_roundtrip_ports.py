"""The same drivers over real ports: pyserial ``loop://``, a pty pair, python-can
``virtual``. Emulators sit at the far end (on a thread for the pty and the CAN bus, as on
the HIL bench); for ``loop://`` the wire format itself is checked end to end."""

from __future__ import annotations

import os
import time
import tty

import numpy as np
import pytest

from drivers import kiss
from drivers.can.codec import NODE_MASK, default_codec
from drivers.devices import (
    BatteryDriver,
    ImuDriver,
    MagnetorquerDriver,
    NozzleDriver,
    RadioDriver,
    ReactionWheelDriver,
    ValveDriver,
    VisionDriver,
)
from drivers.framing import StreamDecoder, encode_frame
from drivers.link import LinkPolicy
from drivers.protocols import radio as rp
from drivers.protocols import vision as vp
from drivers.transports import CanBusConfig, FdByteStream, PythonCanBus, SerialByteStream
from hal.devices.valve import ValveState
from sim.devices.battery import BatteryEmulator
from sim.devices.endpoints import BackgroundServer, CanEndpoint, CobsEndpoint, KissEndpoint
from sim.devices.imu import ImuEmulator
from sim.devices.magnetorquer import MagnetorquerEmulator
from sim.devices.nozzle import NozzleEmulator
from sim.devices.plant import StandalonePlant
from sim.devices.radio import RadioEmulator
from sim.devices.valve import ValveEmulator
from sim.devices.vision import VisionEmulator
from sim.devices.wheel import WheelEmulator

POLICY = LinkPolicy(timeout_s=0.5, retries=2)


def test_loop_url_carries_every_vision_message() -> None:
    """Every vision reply the emulator makes, framed and sent through pyserial loop://,
    decodes to the same payload in the driver's stream decoder."""
    port = SerialByteStream.open("loop://")
    emu = VisionEmulator(StandalonePlant())
    replies = emu.handle(vp.GET_POSE, b"") + emu.handle(vp.GET_FRAME, bytes([vp.FRAME_DEPTH]))
    replies += emu.handle(vp.GET_CHUNKS, vp.encode_get_chunks(emu.transfer_id, [0, 3]))
    replies += emu.handle(0x55, b"")
    payloads = [bytes([k, 9]) + b for k, b in replies]
    dec, out = StreamDecoder(), []
    for p in payloads:
        port.write(encode_frame(p))
        out += dec.feed(port.read(4096, 0.2))
    while len(out) < len(payloads) and (chunk := port.read(4096, 0.2)):
        out += dec.feed(chunk)
    assert out == payloads
    assert vp.decode_pose(out[0][2:]).target_seen
    assert out[-1][0] == vp.NACK
    port.close()


def test_loop_url_carries_every_radio_message() -> None:
    """KISS data and control frames of the radio survive pyserial loop://."""
    port = SerialByteStream.open("loop://")
    frames = [
        kiss.encode(b"\xc0\xdb\x00pkt", kiss.KissCommand.DATA, crc=True),
        kiss.encode(rp.encode_control(rp.SET_TX_POWER, 1, b"\x1e"), 6, crc=True),
        kiss.encode(rp.encode_control(rp.ACK, 1, b"\x01\x00"), 6, crc=True),
    ]
    for f in frames:
        port.write(f)
    dec = kiss.KissDecoder(require_crc=True)
    out = dec.feed(port.read(4096, 0.2))
    assert [f.data for f in out] == [kiss.decode_body(f[1:-1]).data for f in frames]
    assert dec.stats.errors == 0
    port.close()


@pytest.fixture
def pty_pair():
    """(driver stream on the slave via pyserial, device stream on the master)."""
    master, slave = os.openpty()
    tty.setraw(slave)
    port = SerialByteStream.open(os.ttyname(slave))
    yield port, FdByteStream(master)
    port.close()
    os.close(slave)
    os.close(master)


def test_vision_driver_over_pty(pty_pair) -> None:
    """Vision driver on a pty (pyserial) against the emulator on the master, on a thread."""
    port, dev = pty_pair
    plant = StandalonePlant()
    driver = VisionDriver(port, time.monotonic, POLICY)
    with BackgroundServer(CobsEndpoint(dev, VisionEmulator(plant), clock=time.monotonic)):
        pose = driver.read_pose()
        frame = driver.read_depth_frame()
    assert pose.valid and np.allclose(pose.r_C_m, plant.target_r_C_m, atol=0.03)
    assert frame.valid and np.nanmin(frame.depth_m) == pytest.approx(2.425, abs=0.01)
    assert driver.health.timeouts == 0


def test_radio_driver_over_pty(pty_pair) -> None:
    """Radio driver on a pty against the emulator: control exchange and packets both ways."""
    port, dev = pty_pair
    emu = RadioEmulator(StandalonePlant())
    driver = RadioDriver(port, time.monotonic, POLICY)
    with BackgroundServer(KissEndpoint(dev, emu, clock=time.monotonic)):
        assert driver.set_tx_power_dbm(20).ok
        assert driver.send_packet(b"hello ground").ok
        emu.deliver(b"hello module", rssi_dbm=-90.0)
        status = driver.read_status()
        deadline = time.monotonic() + 2.0
        packets = []
        while not packets and time.monotonic() < deadline:
            packets = driver.receive_packets()
            time.sleep(0.002)
    assert status.valid and status.tx_power_dbm == 20
    assert [p.data for p in packets] == [b"hello module"]
    assert emu.air_out[-1][1] == b"hello ground"


def test_can_drivers_over_python_can_virtual() -> None:
    """Every CAN driver over python-can ``virtual`` (one bus object per node, each with
    its own filters, like sockets on socketcan), emulators serviced on a thread."""
    plant = StandalonePlant()
    cfg = CanBusConfig(interface="virtual", channel="t-roundtrip", fd=True)
    emus = [WheelEmulator(plant, i) for i in range(3)] + [
        BatteryEmulator(plant), ValveEmulator(plant), NozzleEmulator(plant), ImuEmulator(plant),
        MagnetorquerEmulator(plant),
    ]  # fmt: skip
    buses = [PythonCanBus.open(cfg) for _ in range(2 * len(emus))]
    endpoints = [CanEndpoint(buses[i], e, clock=time.monotonic) for i, e in enumerate(emus)]
    b = iter(buses[len(emus) :])
    clock = time.monotonic
    wheels = [ReactionWheelDriver(next(b), i, clock, POLICY) for i in range(3)]
    battery = BatteryDriver(next(b), 0, clock, POLICY)
    valve = ValveDriver(next(b), 0, clock, POLICY)
    nozzle = NozzleDriver(next(b), 0, clock, POLICY)
    imu = ImuDriver(next(b), 0, clock, POLICY)
    mtq = MagnetorquerDriver(next(b), 0, clock, POLICY)
    try:
        with BackgroundServer(*endpoints, poll_s=0.004):
            assert all(w.set_torque_nm(0.0005 * (i + 1)).ok for i, w in enumerate(wheels))
            tel = [w.read_telemetry() for w in wheels]
            bat = battery.read_telemetry()
            assert valve.arm().ok and valve.open().ok
            vt = valve.read_telemetry()
            assert nozzle.fire(0b0101, 0.01).ok
            nt = nozzle.read_telemetry()
            it = imu.read()
            assert mtq.set_dipole_am2(np.array([0.0, 0.1, 0.0])).ok
    finally:
        for bus in buses:
            bus.close()
    assert [t.torque_cmd_nm for t in tel] == pytest.approx([0.0005, 0.001, 0.0015], abs=1e-6)
    assert bat.valid and bat.state_of_charge == pytest.approx(0.8, abs=0.005)
    assert vt.state is ValveState.OPEN
    assert nt.firing_mask == 0b0101
    assert it.valid and np.allclose(it.b_B_t, plant.b_B, atol=2.5e-7)
    assert np.allclose(plant.dipole_am2, [0.0, 0.1, 0.0], atol=1e-4)
    assert default_codec().message("IMU_TLM").is_fd


def test_vision_driver_over_socket_url() -> None:
    """pyserial ``socket://`` (a TCP bench link): the driver against the emulator on the
    accepted socket (FdByteStream on its descriptor), on a thread."""
    import socket

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    port = SerialByteStream.open(f"socket://127.0.0.1:{server.getsockname()[1]}")
    conn, _ = server.accept()
    plant = StandalonePlant()
    try:
        endpoint = CobsEndpoint(FdByteStream(os.dup(conn.fileno())), VisionEmulator(plant),
                                clock=time.monotonic)  # fmt: skip
        driver = VisionDriver(port, time.monotonic, POLICY)
        with BackgroundServer(endpoint):
            pose = driver.read_pose()
            frame = driver.read_depth_frame()
        endpoint.stream.close()
    finally:
        port.close()
        conn.close()
        server.close()
    assert pose.valid and frame.valid
    assert np.nanmin(frame.depth_m) == pytest.approx(2.425, abs=0.01)


def test_every_classic_can_message_over_python_can_serial_on_loop_url() -> None:
    """CAN over a serial line: python-can's ``serial`` interface on pyserial ``loop://``
    (classic frames only; IMU_TLM is FD and goes over CAN FD). Each DBC message, encoded by
    the codec, comes back decoded to the same signals."""
    codec = default_codec()
    bus = PythonCanBus.open(CanBusConfig(interface="serial", channel="loop://"))
    try:
        for msg in codec.db.messages:
            if msg.is_fd or msg.frame_id & NODE_MASK:  # node instances: node 3 of a base
                continue
            frame = codec.encode(msg.name, 3, {"Counter": 9})
            bus.send(frame)
            got = bus.receive(0.5)
            assert got is not None and got.arbitration_id == frame.arbitration_id
            assert got.data == frame.data
            assert codec.decode(got).signals == codec.decode(frame).signals
    finally:
        bus.close()
