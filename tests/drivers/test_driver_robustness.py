"""Drivers on a hostile wire (hypothesis): garbage bytes, bit flips and cut-up reads
between driver and device, or rogue frames on the CAN bus. A driver never raises, never
returns a valid reading that the device did not send, and recovers once the wire is
clean again."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.devices import ImuDriver, RadioDriver, VisionDriver
from drivers.link import LinkPolicy
from drivers.transports import MemoryByteStream, MemoryCanHub, stream_pair
from hal.transport import CanFrame
from sim.devices.endpoints import CanEndpoint, CobsEndpoint, KissEndpoint
from sim.devices.imu import ImuEmulator, ImuParams
from sim.devices.models.raycast import CameraParams
from sim.devices.plant import StandalonePlant
from sim.devices.radio import RadioEmulator
from sim.devices.vision import VisionEmulator, VisionParams

SETTINGS = settings(max_examples=40, derandomize=True, deadline=None)
POLICY = LinkPolicy(retries=1)
CLEAN = VisionParams(
    camera=CameraParams(width_px=32, height_px=24),
    depth_noise_m=0.0, position_noise_m=0.0, attitude_noise_rad=0.0,
)  # fmt: skip


class Tap:
    """Sits between the driver's pipe and the device's pipe and mangles the replies."""

    def __init__(self, seed: int, rate: float) -> None:
        self.rng = np.random.default_rng(seed)
        self.rate = rate
        self.driver_end, self._near = stream_pair()
        self._far, self.device_end = stream_pair()
        self._near.set_service(self._forward)

    def _forward(self) -> None:
        self._far.write(self._near.read(1 << 16))
        reply = bytearray(self._far.read(1 << 16))
        out = bytearray()
        for b in reply:
            r = self.rng.random()
            if r < self.rate / 3:
                b ^= 1 << int(self.rng.integers(8))  # bit flip
            elif r < 2 * self.rate / 3:
                out += self.rng.integers(0, 256, int(self.rng.integers(1, 6)), np.uint8).tobytes()
            elif r < self.rate:
                continue  # byte lost
            out.append(b)
        self._near.write(bytes(out))


def _stream_rig(kind: str, seed: int, rate: float):
    plant = StandalonePlant()
    tap = Tap(seed, rate)
    if kind == "vision":
        emu = VisionEmulator(plant, CLEAN)
        CobsEndpoint(tap.device_end, emu).attach()
        return plant, tap, emu, VisionDriver(tap.driver_end, plant.t_s, POLICY)
    emu = RadioEmulator(plant)
    KissEndpoint(tap.device_end, emu).attach()
    return plant, tap, emu, RadioDriver(tap.driver_end, plant.t_s, POLICY)


@SETTINGS
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 0.05))
def test_vision_on_a_hostile_wire(seed: int, rate: float) -> None:
    """Valid poses are exactly the (noise-free) pose sent, valid depth frames exactly the
    ray cast; corrupt ones are dropped and counted; a clean wire works at once."""
    plant, tap, _, v = _stream_rig("vision", seed, rate)
    r32 = np.asarray(plant.target_r_C_m, dtype=np.float32).astype(float)
    truth = None
    for _ in range(3):
        pose = v.read_pose()
        if pose.valid:
            assert np.array_equal(pose.r_C_m, r32)
        frame = v.read_depth_frame()
        if frame.valid:
            truth = truth if truth is not None else _clean_frame(plant)
            assert np.array_equal(np.isnan(frame.depth_m), np.isnan(truth))
            assert np.allclose(frame.depth_m, truth, equal_nan=True)
    tap.rate = 0.0
    assert v.read_pose().valid and v.read_depth_frame().valid


@SETTINGS
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 0.05))
def test_radio_on_a_hostile_wire(seed: int, rate: float) -> None:
    """Packets that come through are packets that were sent; a valid status carries the
    power that was set; a clean wire works at once."""
    _, tap, emu, radio = _stream_rig("radio", seed, rate)
    sent = [bytes([i]) * (i + 1) for i in range(6)]
    for p in sent:
        emu.deliver(p, rssi_dbm=-100.0)
    ok = radio.set_tx_power_dbm(21).ok
    got = radio.receive_packets()
    assert all(p.data in sent for p in got)
    status = radio.read_status()
    if status.valid and ok:
        assert status.tx_power_dbm == 21
    tap.rate = 0.0
    assert radio.read_status().valid


@SETTINGS
@given(st.lists(st.tuples(st.integers(0, 0x7FF), st.binary(max_size=8)), max_size=20))
def test_imu_with_rogue_frames_on_the_bus(rogue: list[tuple[int, bytes]]) -> None:
    """Arbitrary frames from a rogue node before each reply: every valid IMU reading is the
    plant's noise-free rate and field (to the wire's resolution)."""
    plant = StandalonePlant(w_B=np.array([0.01, 0.02, -0.03]))
    hub = MemoryCanHub()
    emu = ImuEmulator(plant, ImuParams(gyro_noise_radps=0.0, mag_noise_t=0.0))
    CanEndpoint(hub.node("imu"), emu).attach()
    rogue_node = hub.node("rogue")
    frames = iter(rogue * 3)

    def babble() -> None:
        for _ in range(3):
            item = next(frames, None)
            if item is not None:
                rogue_node.send(CanFrame(item[0], item[1]))

    rogue_node.set_service(babble)
    imu = ImuDriver(hub.node("obc"), 0, plant.t_s, POLICY, configure_filters=False)
    for _ in range(5):
        r = imu.read()
        if r.valid:
            assert np.allclose(r.w_B_radps, plant.w_B, atol=1e-6)
            assert np.allclose(r.b_B_t, plant.b_B, atol=1e-10)
    assert imu.read().valid


def _clean_frame(plant: StandalonePlant) -> np.ndarray:
    """The same frame over a clean in-memory wire."""
    a, b = stream_pair()
    assert isinstance(a, MemoryByteStream)
    CobsEndpoint(b, VisionEmulator(plant, CLEAN)).attach()
    return VisionDriver(a, plant.t_s).read_depth_frame().depth_m


def test_frames_get_through_a_lightly_mangled_wire() -> None:
    """The property above is not vacuous: at 0.2 % mangled bytes, depth frames arrive valid
    and exact, after dropped frames were counted and chunks asked for again."""
    plant, _, _, v = _stream_rig("vision", seed=11, rate=0.002)
    v.link.tracker.policy = LinkPolicy(retries=4)
    frames = [v.read_depth_frame() for _ in range(4)]
    assert sum(f.valid for f in frames) >= 2
    assert v.health.corrupt_frames > 0
    truth = _clean_frame(plant)
    assert all(np.allclose(f.depth_m, truth, equal_nan=True) for f in frames if f.valid)
