"""Serial devices of the bench on pty pairs, driven from another process (no CAN, no
network namespace needed: this part runs everywhere).

References: the UART's 8N1 line time (10 bits per byte at the baud rate) bounds a
transfer from below: the depth frame cannot arrive before the bench's reply bytes have
crossed the line; the depth image itself equals the one the same emulator gives in
process (``sim.devices.rig.InMemoryRig`` on a ``StandalonePlant``, same target pose);
the radio emulator puts on the air exactly what the driver sent.
"""

from __future__ import annotations

import os
import time
import tty
from pathlib import Path

import numpy as np
import pytest

from drivers.devices import RadioDriver, VisionDriver
from drivers.link import LinkPolicy
from drivers.transports.fd_stream import FdByteStream
from drivers.transports.serial_port import SerialByteStream
from sim.devices.plant import StandalonePlant
from sim.devices.rig import InMemoryRig
from tests.hil.harness import bench_process

BENCH = """
[serial.vision]
device = "vision"
baudrate = 115200

[serial.uhf]
device = "radio"
baudrate = 9600
"""


@pytest.mark.hil
@pytest.mark.timeout(60)
def test_depth_frame_over_a_paced_pty(tmp_path: Path) -> None:
    """A depth frame at 115200 baud takes at least its line time, at most 1.5 × + 0.5 s;
    its pixels equal the in-process emulator's; a radio packet reaches the air."""
    cfg = tmp_path / "bench.toml"
    cfg.write_text(BENCH)
    # at 115200 baud each read returns ~10-20 bytes: the default max_reads bounds reads
    # without progress, so the transfer is not cut off (drivers/link.py)
    policy = LinkPolicy(timeout_s=0.5, retries=2, not_responding_after=3)
    with bench_process(cfg, tmp_path, []) as b:
        ports = b["ports"]["serial"]
        vs = SerialByteStream.open(ports["vision"]["path"], 115200)
        rs = SerialByteStream.open(ports["uhf"]["path"], 9600)
        vision = VisionDriver(vs, time.monotonic, policy)
        radio = RadioDriver(rs, time.monotonic, policy)
        t0 = time.monotonic()
        frame = vision.read_depth_frame()
        elapsed = time.monotonic() - t0
        packet = bytes(range(64))
        sent = radio.send_packet(packet)
        time.sleep(0.3)  # ~80 bytes at 9600 baud: 85 ms on the line
        vs.close()
        rs.close()
    truth = b["truth"]
    assert frame.valid, frame.fault
    assert sent.ok, sent
    line_s = truth["serial"]["vision"]["bytes_from_device"] * 10 / 115200
    assert line_s > 0.1  # a frame of kilobytes
    assert line_s <= elapsed <= 1.5 * line_s + 0.5, (line_s, elapsed)
    ref_rig = InMemoryRig(StandalonePlant())
    ref = ref_rig.drivers().vision.read_depth_frame()
    np.testing.assert_allclose(frame.depth_m, ref.depth_m, equal_nan=True, atol=1e-3)
    assert truth["emulators"]["radio"]["packets_on_air"] == 1
    assert truth["serial"]["uhf"]["bytes_to_device"] >= len(packet)
    for name in ("vision", "radio"):
        assert truth["endpoints"][name]["bad_requests"] == 0
        h = (vision if name == "vision" else radio).health
        assert h.corrupt_frames == 0 and h.garbage_bytes == 0 and h.timeouts == 0, h


@pytest.mark.hil
@pytest.mark.timeout(60)
def test_given_serial_path(tmp_path: Path) -> None:
    """``path = <device>`` (a USB-serial adapter on a real bench): the bench opens that
    port with pyserial; here a pty made by the test stands in for the adapter, the driver
    on its other side gets the same pose the in-process emulator gives."""
    master, slave = os.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)
    os.close(slave)  # the bench opens it by path
    cfg = tmp_path / "bench.toml"
    cfg.write_text(f'[serial.v]\ndevice = "vision"\npath = "{path}"\nbaudrate = 921600\n')
    stream = FdByteStream(master)
    try:
        with bench_process(cfg, tmp_path, []) as b:
            assert b["ports"]["serial"]["v"]["path"] == path
            assert b["ports"]["serial"]["v"]["paced"] is False  # a real UART paces itself
            pose = VisionDriver(stream, time.monotonic).read_pose()
    finally:
        stream.close()
    ref = InMemoryRig(StandalonePlant()).drivers().vision.read_pose()
    assert pose.valid and ref.valid
    np.testing.assert_allclose(pose.r_C_m, ref.r_C_m, atol=1e-6)
    assert b["truth"]["endpoints"]["vision"]["requests"] >= 1
