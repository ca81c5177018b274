"""Device models against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim.devices.battery import BatteryEmulator
from sim.devices.imu import ImuEmulator, ImuParams
from sim.devices.models.battery import BatteryModel, BatteryParams
from sim.devices.models.inflatable import InflatableModel, InflatableParams
from sim.devices.models.raycast import CameraParams, depth_image, halfspaces, raycast
from sim.devices.models.sublimation import NAPHTHALENE, R_GAS
from sim.devices.models.thruster import G0, ThrusterParams
from sim.devices.models.wheel import IDLE, WheelController, WheelParams
from sim.devices.nozzle import NozzleEmulator
from sim.devices.plant import StandalonePlant, cube_vertices
from sim.devices.rig import InMemoryRig


# ------------------------------------------------------------------ battery
def test_battery_energy_balance_closed_form() -> None:
    """E(t) = E0 + (P_solar,max cos θ − P_load) t while neither full nor empty (energy
    bookkeeping); SoC = E / 38 Wh."""
    m = BatteryModel(BatteryParams(soc0=0.5))
    theta = math.radians(60.0)
    sun = np.array([math.sin(theta), 0.0, math.cos(theta)])
    for _ in range(3600):
        m.step(1.0, sun, extra_load_w=0.25)
    p_net = 2.0 * math.cos(theta) - (0.6 + 1.5 + 0.8 + 0.25)
    assert m.energy_j == pytest.approx(0.5 * 38 * 3600 + p_net * 3600, rel=1e-12)
    assert m.soc == pytest.approx(0.5 + p_net / 38.0, rel=1e-12)
    assert m.solar_in_j - m.load_out_j == pytest.approx(p_net * 3600, rel=1e-12)


def test_battery_full_clips_and_counts_the_excess() -> None:
    """Charging a full battery keeps it at 38 Wh; the energy not stored is counted:
    E0 + ∫P_net dt = E + clipped (conservation)."""
    m = BatteryModel(BatteryParams(soc0=1.0, base_load_w=0.0, switches0=0))
    for _ in range(100):
        m.step(10.0, np.array([0.0, 0.0, 1.0]))
    assert m.energy_j == pytest.approx(38 * 3600)
    assert m.clipped_j == pytest.approx(2.0 * 1000.0)


def test_solar_input_follows_the_cosine_law() -> None:
    """P = 2 W · max(0, cos θ); 0 behind the panel and in eclipse."""
    m = BatteryModel()
    for deg in (0, 30, 60, 89):
        t = math.radians(deg)
        assert m.solar_power_w(np.array([math.sin(t), 0, math.cos(t)])) == pytest.approx(
            2.0 * math.cos(t)
        )
    assert m.solar_power_w(np.array([0, 0, -1.0])) == 0.0
    assert m.solar_power_w(None) == 0.0


def test_voltage_curve_is_monotonic_and_in_li_ion_range() -> None:
    """Open-circuit voltage of the 2S pack rises with SoC from 6.0 V to 8.4 V."""
    m = BatteryModel()
    v = []
    for soc in np.linspace(0, 1, 21):
        m.energy_j = soc * m.capacity_j
        v.append(m.ocv_v())
    assert v[0] == pytest.approx(6.0) and v[-1] == pytest.approx(8.4)
    assert np.all(np.diff(v) > 0)


def test_battery_soc_seen_through_the_driver_matches_the_balance() -> None:
    """Over 2 h in eclipse with the default loads the SoC the driver reads drops by
    P_load·t / 38 Wh (within the 0.5 % quantisation of the wire)."""
    plant = StandalonePlant(sun=None)
    rig = InMemoryRig(plant)
    bat = rig.drivers().battery
    soc0 = bat.read_telemetry().state_of_charge
    for _ in range(120):
        plant.advance(60.0)
        rig.advance()
    soc1 = bat.read_telemetry().state_of_charge
    assert soc0 - soc1 == pytest.approx((0.6 + 1.5 + 0.8) * 2.0 / 38.0, abs=0.0051)
    assert isinstance(rig.battery, BatteryEmulator)


# ------------------------------------------------------------------ thruster
def _burn(params: ThrusterParams, pulse_s: float, dt: float = 1e-3):
    plant = StandalonePlant(mass_kg=1.3)
    emu = NozzleEmulator(plant, params)
    emu.handle("NOZZLE_CMD", {"Action": 1, "FireMask": 15, "PulseDuration": pulse_s,
                              "HeaterOn": 0, "HeaterSetpoint": 0})  # fmt: skip
    for _ in range(round((pulse_s + 0.05) / dt)):
        emu.prepare(dt)
        plant.advance(dt)
        emu.advance()
    return plant, emu


def test_tsiolkovsky_mass_drop_and_delta_v() -> None:
    """All four nozzles at nominal temperature: F = 0.5 N, ṁ = F/(g0 Isp), so a 0.3 s burn
    uses F·t/(g0 Isp) of propellant and gives Δv = g0 Isp ln(m0/mf) (Tsiolkovsky)."""
    params = ThrusterParams(t_environment_k=313.15)  # stays at the nominal temperature
    plant, emu = _burn(params, 0.3)
    used = 0.5 * 0.3 / (G0 * 0.6)
    assert params.propellant_kg - emu.model.propellant_kg == pytest.approx(used, rel=1e-9)
    assert 1.3 - plant.mass_kg == pytest.approx(used, rel=1e-9)
    assert plant.delta_v_mps == pytest.approx(G0 * 0.6 * math.log(1.3 / plant.mass_kg), rel=1e-6)
    assert emu.model.impulse_ns == pytest.approx(0.5 * 0.3, rel=1e-9)


def test_whole_propellant_gives_spec_delta_v() -> None:
    """Burning all 60 g (m0 1.3 kg → mf 1.24 kg) with Isp 0.6 s gives g0·Isp·ln(1.3/1.24)
    ≈ 0.278 m/s (SPEC §2: compute, do not copy 0.36–0.4); thrust stops when empty."""
    plant, emu = _burn(ThrusterParams(t_environment_k=313.15), 1.0)
    assert emu.model.propellant_kg == pytest.approx(0.0, abs=1e-12)
    assert plant.mass_kg == pytest.approx(1.24, rel=1e-9)
    expected = G0 * 0.6 * math.log(1.3 / 1.24)
    assert expected == pytest.approx(0.278, abs=0.001)
    assert plant.delta_v_mps == pytest.approx(expected, rel=1e-5)
    assert not plant.nozzle_thrust_n.any()


def test_clausius_clapeyron_and_thrust_scaling() -> None:
    """ln(p2/p1) = −ΔH/R (1/T2 − 1/T1); p(T_ref) = p_ref; thrust scales with pressure, 0.5 N
    for four nozzles at the nominal temperature."""
    s = NAPHTHALENE
    assert s.vapour_pressure_pa(298.15) == pytest.approx(10.9)
    p1, p2 = s.vapour_pressure_pa(290.0), s.vapour_pressure_pa(330.0)
    assert math.log(p2 / p1) == pytest.approx(-72.6e3 / R_GAS * (1 / 330.0 - 1 / 290.0))
    plant = StandalonePlant()
    emu = NozzleEmulator(plant, ThrusterParams(t_initial_k=323.15, t_environment_k=323.15))
    emu.model.fire(0.0, 0b0011, 1.0)
    thrust = emu.model.nozzle_thrust_n(0.0)
    ratio = s.vapour_pressure_pa(323.15) / s.vapour_pressure_pa(313.15)
    assert thrust.sum() == pytest.approx(0.25 * ratio)
    with pytest.raises(ValueError, match="temperature_k"):
        s.vapour_pressure_pa(0.0)


# ------------------------------------------------------------------ inflatable
def test_inflation_and_leak_closed_form() -> None:
    """Open: p(t) = p∞ (1 − e^{−t/τ}), 1/τ = 1/τ_f + 1/τ_l, p∞ = p_s τ/τ_f; closed:
    p decays as e^{−t/τ_l}. Exact for any step."""
    params = InflatableParams(tau_fill_s=50.0, tau_leak_s=500.0)
    m = InflatableModel(params)
    m.open = True
    for _ in range(7):
        m.step(30.0)
    tau = 1 / (1 / 50.0 + 1 / 500.0)
    p_s = params.sublimate.vapour_pressure_pa(params.temperature_k)
    assert m.pressure_pa == pytest.approx(p_s * tau / 50.0 * (1 - math.exp(-210.0 / tau)))
    p0 = m.pressure_pa
    m.open = False
    m.step(400.0)
    assert m.pressure_pa == pytest.approx(p0 * math.exp(-400.0 / 500.0))
    assert m.sublimate_kg < params.sublimate_kg


# ------------------------------------------------------------------ wheel
def test_wheel_coast_down_closed_form() -> None:
    """Idle wheel with Coulomb c and viscous b friction (ω ≫ ω_c): J ω̇ = −c − b ω, so
    ω(t) = (ω0 + c/b) e^{−bt/J} − c/b. Euler steps of 1 ms vs the closed form."""
    params = WheelParams(viscous_nms=1e-7)
    ctrl = WheelController(params)
    ctrl.mode = IDLE
    j, w, dt = 2.9e-6, 300.0, 1e-3
    for _ in range(5000):
        w += ctrl.update(w) / j * dt
    c, b = params.coulomb_nm, params.viscous_nms
    expected = (300.0 + c / b) * math.exp(-b * 5.0 / j) - c / b
    assert w == pytest.approx(expected, rel=1e-3)


def test_wheel_speed_limit_stops_the_motor() -> None:
    """In torque mode the controller gives no torque that drives |ω| past the limit."""
    ctrl = WheelController(WheelParams(max_speed_radps=100.0, coulomb_nm=0.0, viscous_nms=0.0))
    ctrl.mode, ctrl.torque_set = 2, 0.001
    assert ctrl.update(100.0) == 0.0 and ctrl.speed_limited
    assert ctrl.update(99.0) == pytest.approx(0.001) and not ctrl.speed_limited
    assert ctrl.update(-100.0) == pytest.approx(0.001)  # braking from the limit is allowed


# ------------------------------------------------------------------ vision ray cast
def test_depth_of_a_cube_face_closed_form() -> None:
    """Cube of edge 1.15 m at z = 3 m facing the camera: every hit pixel has depth
    3 − 0.575 = 2.425 m, and the hit pixels are exactly those whose ray meets the face
    square |x|, |y| ≤ 0.575 at z = 2.425."""
    cam = CameraParams()
    depth = depth_image(cam, cube_vertices(1.15) + np.array([0.0, 0.0, 3.0]))
    d = cam.ray_directions()
    inside = (np.abs(d[:, 0] * 2.425) <= 0.575) & (np.abs(d[:, 1] * 2.425) <= 0.575)
    assert np.array_equal(np.isfinite(depth.ravel()), inside)
    assert np.allclose(depth.ravel()[inside], 2.425, atol=1e-12)


def test_depth_of_a_rotated_cube_edge() -> None:
    """Cube turned 45° about y: the central ray meets the front edge at z = 3 − 0.575·√2;
    the ray x = s·z (s > 0) meets the front face with normal (c, 0, −c), c = cos 45°, whose
    plane is c·x − c·(z − 3) = 0.575, at z = (3c − 0.575) / (c (1 − s)); a ray at x/z = 5
    misses."""
    verts = Rotation.from_euler("y", 45, degrees=True).apply(cube_vertices(1.15)) + np.array(
        [0, 0, 3.0]
    )
    planes = halfspaces(verts)
    s = 0.05
    t = raycast(planes, np.array([[0.0, 0.0, 1.0], [s, 0.0, 1.0], [5.0, 0.0, 1.0]]))
    assert t[0] == pytest.approx(3 - 0.575 * math.sqrt(2))
    c = math.cos(math.radians(45))
    assert t[1] == pytest.approx((3 * c - 0.575) / (c * (1 - s)))
    assert math.isinf(t[2])


def test_camera_inside_or_behind_gives_no_return() -> None:
    """Target behind the camera or around it: no returns (NaN)."""
    cam = CameraParams(width_px=8, height_px=6)
    assert np.all(np.isnan(depth_image(cam, cube_vertices(1.0) + np.array([0, 0, -3.0]))))
    assert np.all(np.isnan(depth_image(cam, cube_vertices(1.0))))


# ------------------------------------------------------------------ IMU
def test_imu_noise_and_bias_statistics() -> None:
    """Sample mean = truth + bias and sample std = σ (2000 samples: within 4 standard
    errors)."""
    plant = StandalonePlant(w_B=np.array([0.1, 0.0, -0.1]))
    params = ImuParams(gyro_noise_radps=1e-3, gyro_bias_radps=(1e-3, 0, 0), seed=9)
    emu = ImuEmulator(plant, params)
    w = np.array([emu.sample()[0] for _ in range(2000)])
    se = 1e-3 / math.sqrt(2000)
    assert np.allclose(w.mean(axis=0), plant.w_B + np.array([1e-3, 0, 0]), atol=4 * se)
    assert np.allclose(w.std(axis=0), 1e-3, rtol=0.1)
