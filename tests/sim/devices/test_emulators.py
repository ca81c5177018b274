"""Emulator behaviour a real board of each kind has: refusals, limits, no-lock cases."""

from __future__ import annotations

import numpy as np
import pytest

from drivers import kiss
from drivers.devices import MagnetorquerDriver
from drivers.devices.valve import ARM_KEY
from drivers.protocols import radio as rp
from drivers.protocols import vision as vp
from drivers.transports import MemoryCanHub
from hal.transport import CanFrame
from sim.devices.endpoints import CanEndpoint
from sim.devices.magnetorquer import MagnetorquerEmulator
from sim.devices.plant import StandalonePlant, cube_vertices
from sim.devices.radio import RadioEmulator
from sim.devices.rig import InMemoryRig
from sim.devices.valve import ARMED, CLOSED, OPEN, ValveEmulator
from sim.devices.vision import VisionEmulator


def test_vision_without_the_target_in_view_reports_no_lock() -> None:
    """Target behind the camera: pose not seen (reading invalid, no fault); depth frame has
    no returns at all."""
    plant = StandalonePlant(target_r_C_m=np.array([0.0, 0.0, -5.0]))
    d = InMemoryRig(plant).drivers()
    pose = d.vision.read_pose()
    assert not pose.target_seen and not pose.valid
    frame = d.vision.read_depth_frame()
    assert frame.valid and np.all(np.isnan(frame.depth_m))


def test_vision_refuses_bad_requests() -> None:
    """Unknown command, bad frame kind, unknown transfer: NACK with the reason."""
    emu = VisionEmulator(StandalonePlant())
    assert emu.handle(0x42, b"") == [(vp.NACK, bytes([0x42, vp.NACK_UNKNOWN]))]
    assert emu.handle(vp.GET_FRAME, b"\x07") == [(vp.NACK, bytes([vp.GET_FRAME, vp.NACK_BAD_ARGS]))]
    got = emu.handle(vp.GET_CHUNKS, vp.encode_get_chunks(999, [0]))
    assert got == [(vp.NACK, bytes([vp.GET_CHUNKS, vp.NACK_NO_TRANSFER]))]
    assert emu.handle(vp.GET_CHUNKS, b"\x01")[0][0] == vp.NACK


def test_valve_state_machine() -> None:
    """Arm needs the key and CLOSED; open needs the key and ARMED; disarm only from ARMED;
    close always closes."""
    emu = ValveEmulator(StandalonePlant())

    def cmd(action: int, key: int = ARM_KEY) -> tuple[int, int]:
        s = emu.handle("VALVE_CMD", {"Action": action, "ArmKey": key})[0][1]
        return s["State"], s["Rejected"]

    assert cmd(1, key=0x1234) == (CLOSED, 1)
    assert cmd(3) == (CLOSED, 1)
    assert cmd(1) == (ARMED, 0)
    assert cmd(3, key=0) == (ARMED, 1)
    assert cmd(3) == (OPEN, 0)
    assert cmd(2) == (OPEN, 1)
    assert cmd(4) == (CLOSED, 0)


def test_magnetorquer_board_saturates_at_its_maximum_current() -> None:
    """A command beyond 0.25 A is clipped by the board, flagged per axis, and the plant
    gets the clipped dipole."""
    plant = StandalonePlant()
    hub = MemoryCanHub()
    CanEndpoint(hub.node("mtq"), MagnetorquerEmulator(plant)).attach()
    drv = MagnetorquerDriver(hub.node("obc"), 0, plant.t_s, max_dipole_am2=0.4)
    assert drv.set_dipole_am2(np.array([0.3, 0.0, -0.1])).ok
    t = drv.read_telemetry()
    assert t.saturated == (True, False, False)
    assert np.allclose(plant.dipole_am2, [0.2, 0.0, -0.1], atol=1e-4)


def test_radio_refuses_bad_settings_and_ignores_other_ports() -> None:
    """Power outside 0..33 dBm and beacon periods outside 1..3600 s are refused (ACK with
    result 1, state unchanged); frames on port 1 are ignored."""
    emu = RadioEmulator(StandalonePlant())
    hw = kiss.KissCommand.SET_HARDWARE
    bad_power = kiss.KissFrame(hw, 0, rp.encode_control(rp.SET_TX_POWER, 4, b"\x64"))
    assert emu.handle_frame(bad_power) == [(hw, rp.encode_control(rp.ACK, 4, b"\x01\x01"))]
    assert emu.tx_power_dbm == 27
    beacon_args = rp.encode_beacon(True, 0.1, b"x")
    bad_beacon = kiss.KissFrame(hw, 0, rp.encode_control(rp.SET_BEACON, 5, beacon_args))
    assert emu.handle_frame(bad_beacon)[0][1][-1] == 1 and not emu.beacon_enabled
    assert emu.handle_frame(kiss.KissFrame(0, 1, b"other port")) == []
    assert emu.sent == 0


def test_can_endpoint_counts_bad_requests_and_ignores_other_nodes() -> None:
    """Undecodable frames are counted; requests for another node get no answer."""
    plant = StandalonePlant()
    hub = MemoryCanHub()
    ep = CanEndpoint(hub.node("mtq"), MagnetorquerEmulator(plant, node=2),
                     configure_filters=False)  # fmt: skip
    obc = hub.node("obc")
    obc.send(CanFrame(0x502, b"\x00" * 8))  # right id, bad CRC
    obc.send(ep.codec.encode("MTQ_CMD", 1, {"Action": 0}))  # node 1, not 2
    ep.service()
    assert ep.bad_requests == 1 and ep.requests == 0 and obc.receive(0.0) is None


def test_standalone_plant_rejects_negative_steps() -> None:
    """A negative step is refused, naming it, and time does not move."""
    plant = StandalonePlant()
    with pytest.raises(ValueError, match=r"dt_s=-1\.0"):
        plant.advance(-1.0)
    assert plant.t == 0.0


def test_pose_noise_quaternion_product_matches_scipy() -> None:
    """The emulator's own quaternion product and rotation-vector conversion (numpy and
    plain-float versions) agree with scipy's Rotation (independent reference), up to the
    sign of q."""
    from scipy.spatial.transform import Rotation

    from sim.devices.vision import _quat_mul, _quat_mul_f, _small_rotation, _small_rotation_f

    rng = np.random.default_rng(7)
    for _ in range(20):
        v, q = rng.normal(size=3), Rotation.random(random_state=rng).as_quat()
        ours = _quat_mul(_small_rotation(v), q)
        ref = (Rotation.from_rotvec(v) * Rotation.from_quat(q)).as_quat()
        assert np.allclose(ours, ref) or np.allclose(ours, -ref)
        # the plain-float versions the pose path uses give the same quaternion
        fast = _quat_mul_f(_small_rotation_f(*v.tolist()), tuple(q.tolist()))
        assert np.allclose(fast, ours, rtol=0.0, atol=1e-15)
    assert _small_rotation_f(0.0, 0.0, 0.0) == (0.0, 0.0, 0.0, 1.0)


def test_target_in_camera_frame() -> None:
    """Camera-frame geometry from inertial poses (scipy Rotation as reference): with all
    frames aligned the target 3 m ahead is at r_C = (0, 0, 3); a module turned 90° about x
    (boresight along inertial −y) with its camera 5 cm forward sees a target at
    (0, −3, 0) at r_C = (0, 0, 2.95), q_CT = q_IB⁻¹ ⊗ q_IT, and vertices = q_CT·v_T + r_C."""
    from scipy.spatial.transform import Rotation

    from sim.devices.plant import target_in_camera

    verts = cube_vertices(1.0)
    ident = np.array([0.0, 0.0, 0.0, 1.0])
    v_C, r_C, q_CT = target_in_camera(verts, np.array([0, 0, 3.0]), ident, np.zeros(3), ident)
    assert np.allclose(r_C, [0, 0, 3]) and np.allclose(v_C, verts + np.array([0, 0, 3.0]))
    q_IB = Rotation.from_euler("x", 90, degrees=True).as_quat()  # body z → inertial −y
    q_IT = Rotation.from_euler("z", 30, degrees=True).as_quat()
    v_C, r_C, q_CT = target_in_camera(verts, np.array([0, -3.0, 0]), q_IT, np.zeros(3), q_IB,
                                      r_B_camera_m=np.array([0, 0, 0.05]))  # fmt: skip
    assert np.allclose(r_C, [0, 0, 2.95])
    assert np.allclose(v_C, Rotation.from_quat(q_CT).apply(verts) + r_C)
    expected = Rotation.from_quat(q_IB).inv() * Rotation.from_quat(q_IT)
    assert np.allclose(Rotation.from_quat(q_CT).as_matrix(), expected.as_matrix())


@pytest.mark.parametrize(
    ("device", "signal", "call"),
    [("imu", "Status", "imu.read"), ("nozzle", "Fault", "nozzle.read_telemetry"),
     ("magnetorquer", "Fault", "magnetorquer.read_telemetry")],
)  # fmt: skip
def test_device_reported_faults_make_readings_invalid(device: str, signal: str, call: str) -> None:
    """A device's own fault/status bit gives valid=False with Fault.DEVICE_ERROR."""
    from hal.health import Fault
    from sim.devices.faults import FaultConfig

    rig = InMemoryRig(StandalonePlant(), {device: FaultConfig(stuck={signal: 1.0})})
    d = rig.drivers()
    obj, meth = call.split(".")
    reading = getattr(getattr(d, obj), meth)()
    assert not reading.valid and reading.fault is Fault.DEVICE_ERROR
    assert getattr(d, obj).health.device_errors == 1
