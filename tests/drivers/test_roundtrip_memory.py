"""Every driver against its emulator over the in-memory transports (synchronous, no
threads): what the driver reports is what the device side (plant + model) holds."""

from __future__ import annotations

import numpy as np
import pytest

from drivers.protocols import radio as rp
from hal.devices.valve import ValveState
from hal.devices.wheel import WheelMode
from hal.health import Fault, LinkState
from sim.devices.models.raycast import depth_image
from sim.devices.plant import StandalonePlant
from sim.devices.rig import InMemoryRig


@pytest.fixture
def rig() -> tuple[StandalonePlant, InMemoryRig]:
    plant = StandalonePlant()
    return plant, InMemoryRig(plant)


def test_imu_reports_plant_rate_and_field(rig) -> None:
    """Gyro and magnetometer equal the plant's ω_B and B_B within 5 σ of the sensor noise."""
    plant, r = rig
    plant.w_B = np.array([0.01, -0.02, 0.03])
    imu = r.drivers().imu
    reading = imu.read()
    assert reading.valid and reading.fault is Fault.NONE
    assert np.allclose(reading.w_B_radps, plant.w_B, atol=5e-4)
    assert np.allclose(reading.b_B_t, plant.b_B, atol=2.5e-7)
    assert reading.temperature_k == pytest.approx(293.15, abs=0.01)
    assert imu.health.replies == 1 and imu.health.state is LinkState.OK


def test_wheels_torque_and_speed_modes(rig) -> None:
    """Torque mode spins the wheel at (τ − friction)/J; speed mode settles at the
    setpoint; telemetry speed is the plant's wheel speed (within the 0.002 rad/s step)."""
    plant, r = rig
    d = r.drivers()
    assert d.wheels[0].set_torque_nm(0.001).ok
    assert d.wheels[1].set_speed_radps(50.0).ok
    for _ in range(200):
        plant.advance(0.005)
        r.advance()
    t0 = d.wheels[0].read_telemetry()
    assert t0.valid and t0.mode is WheelMode.TORQUE
    assert t0.speed_radps == pytest.approx(plant.wheel_speed[0], abs=0.002)
    friction = 1e-5 + 1e-8 * plant.wheel_speed[0] / 2  # Coulomb + mean viscous
    assert plant.wheel_speed[0] == pytest.approx((0.001 - friction) * 1.0 / 2.9e-6, rel=2e-3)
    assert t0.current_a == pytest.approx(0.02 + 0.001 / 0.005, abs=0.001)
    t1 = d.wheels[1].read_telemetry()
    assert t1.mode is WheelMode.SPEED and t1.speed_radps == pytest.approx(50.0, abs=0.5)
    assert plant.wheel_speed[2] == 0.0  # the third wheel was never commanded


def test_wheel_limits_and_rejected_commands(rig) -> None:
    """Setpoints beyond the limits are refused before sending and change nothing; new
    limits go to the controller, which clips to them."""
    _plant, r = rig
    w = r.drivers().wheels[0]
    before = w.health.requests
    bad = w.set_speed_radps(1e4)
    assert not bad.ok and bad.fault is Fault.REJECTED and "speed_radps=10000.0" in bad.detail
    assert w.set_torque_nm(float("nan")).fault is Fault.REJECTED
    assert w.health.requests == before
    assert w.set_limits(100.0, 0.0005).ok
    assert r.wheels[0].ctrl.max_speed_radps == pytest.approx(100.0)
    assert w.set_torque_nm(0.001).fault is Fault.REJECTED  # above the new 0.5 mN·m
    assert w.set_speed_radps(90.0).ok
    tel = w.read_telemetry()
    assert tel.torque_limited and tel.torque_cmd_nm == pytest.approx(0.0005, abs=1e-6)


def test_battery_telemetry_and_switches(rig) -> None:
    """Battery telemetry equals the model (SoC, voltage, solar at normal incidence); a load
    switch changes the model's switch mask and its load power."""
    _plant, r = rig
    bat = r.drivers().battery
    t = bat.read_telemetry()
    m = r.battery.model
    assert t.valid
    assert t.state_of_charge == pytest.approx(m.soc, abs=0.005)
    assert t.voltage_v == pytest.approx(m.voltage_v(), abs=0.001)
    assert t.solar_power_w == pytest.approx(2.0, abs=0.001)
    assert t.load_switches[:3] == (True, True, False)
    assert bat.set_load_switch(2, True).ok
    assert r.battery.model.switches & 0b100
    t2 = bat.read_telemetry()
    assert t2.load_power_w == pytest.approx(t.load_power_w + 0.5, abs=0.002)
    assert bat.set_load_switch(8, True).fault is Fault.REJECTED


def test_valve_sequence_and_pressure(rig) -> None:
    """Open without arm is refused by the device; arm then open fills the inflatable."""
    plant, r = rig
    v = r.drivers().valve
    refused = v.open()
    assert not refused.ok and refused.fault is Fault.DEVICE_ERROR
    assert v.read_telemetry().state is ValveState.CLOSED
    assert v.arm().ok and v.open().ok
    plant.advance(600.0)
    r.advance()
    t = v.read_telemetry()
    assert t.valid and t.state is ValveState.OPEN
    assert t.pressure_pa == pytest.approx(r.valve.model.pressure_pa, abs=0.001)
    assert t.pressure_pa > 0.05
    assert v.close().ok and v.read_telemetry().state is ValveState.CLOSED


def test_nozzle_fire_heater_and_pressure(rig) -> None:
    """Firing reaches the plant as thrust, the chamber pressure is the vapour pressure."""
    plant, r = rig
    n = r.drivers().nozzle
    assert n.fire(0b1111, 0.05).ok
    assert float(plant.nozzle_thrust_n.sum()) == pytest.approx(0.5, rel=1e-9)
    t = n.read_telemetry()
    expected = r.nozzle.model.p.propellant.vapour_pressure_pa(r.nozzle.model.temperature_k)
    assert t.valid and t.firing_mask == 0b1111 and t.pulses_fired == 1
    assert t.chamber_pressure_pa == pytest.approx(expected, abs=0.02)
    assert n.set_heater(True, 320.0).ok and r.nozzle.model.heater_enabled
    assert n.fire(0, 0.1).fault is Fault.REJECTED
    assert n.fire(1, 10.0).fault is Fault.REJECTED


def test_magnetorquer_dipole_reaches_plant(rig) -> None:
    """The commanded dipole (via coil current) is what the plant gets, within 1e-4 A·m²."""
    plant, r = rig
    m = r.drivers().magnetorquer
    assert m.set_dipole_am2(np.array([0.1, -0.05, 0.2])).ok
    assert np.allclose(plant.dipole_am2, [0.1, -0.05, 0.2], atol=1e-4)
    t = m.read_telemetry()
    assert t.valid and np.allclose(t.m_B_am2, [0.1, -0.05, 0.2], atol=1e-4)
    assert t.saturated == (False, False, False)
    assert m.set_dipole_am2(np.array([0.3, 0, 0])).fault is Fault.REJECTED


def test_vision_pose_depth_and_points(rig) -> None:
    """Pose within the noise of the plant's; the depth frame equals the noise-free ray cast
    within the noise (and the 1 mm quantisation); the point cloud has one point per return."""
    plant, r = rig
    v = r.drivers().vision
    pose = v.read_pose()
    assert pose.valid and np.allclose(pose.r_C_m, plant.target_r_C_m, atol=0.03)
    frame = v.read_depth_frame()
    assert frame.valid and frame.depth_m.shape == (48, 64)
    truth = depth_image(r.vision.p.camera, plant.target_vertices_C_m())
    assert np.array_equal(np.isfinite(frame.depth_m), np.isfinite(truth))
    hit = np.isfinite(truth)
    assert np.max(np.abs(frame.depth_m[hit] - truth[hit])) < 5 * 0.002 + 0.0005
    cloud = v.read_point_cloud()
    assert cloud.valid and cloud.points_C_m.shape == (int(hit.sum()), 3)
    assert np.allclose(cloud.points_C_m[:, 2], 2.425, atol=0.02)
    assert v.transfers_ok == 2 and v.health.corrupt_frames == 0


def test_radio_packets_both_ways_status_power_beacon(rig) -> None:
    """Packets pass through both ways; TX power and beacon settings show in the status;
    the beacon transmits at its period; RSSI is the free-space link budget."""
    plant, r = rig
    radio = r.drivers().radio
    assert radio.send_packet(b"\xc0tm\xdb").ok
    assert r.radio.air_out[-1][1] == b"\xc0tm\xdb"
    r.radio.deliver(b"tc-1")
    r.radio.deliver(b"tc-2")
    got = radio.receive_packets()
    assert [p.data for p in got] == [b"tc-1", b"tc-2"]
    assert radio.set_tx_power_dbm(30).ok
    assert radio.set_tx_power_dbm(40).fault is Fault.REJECTED
    assert radio.set_beacon(True, 5.0, b"BOLAS-1").ok
    status = radio.read_status()
    assert status.valid and status.tx_power_dbm == 30 and status.beacon_enabled
    assert status.rssi_dbm == pytest.approx(r.radio.link_rssi_dbm(), abs=0.1)
    plant.advance(12.0)
    r.advance()
    assert [p for _, p in r.radio.air_out].count(b"BOLAS-1") == 2
    assert radio.read_status().packets_sent == 3
    assert rp.TX_POWER_MAX_DBM == 33
