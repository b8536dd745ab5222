"""Physics of the SITL plant, its environment, sensors and scenario parsing."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from autopilot.config import ConfigError
from autopilot.control.trim import hover_trim
from autopilot.frames import euler_to_quaternion, thrust_vector_frd
from autopilot.types import ActuatorCommand
from autopilot.vehicle.airframe import ActuatorLimits, Airframe, load_airframe
from sitl.environment import Disturbance, Wind
from sitl.plant import Plant
from sitl.plant_state import PlantState, rotation_matrix
from sitl.scenario import (
    DisturbanceConfig,
    Effects,
    Gust,
    InitialState,
    SensorConfig,
    SimConfig,
    TurbulenceConfig,
    WindConfig,
)
from sitl.sensors import Sensors

G = 9.8


@pytest.fixture(scope="module")
def airframe() -> Airframe:
    return load_airframe("default")


def hold(thrust: float, alpha: float = 0.0, beta: float = 0.0) -> ActuatorCommand:
    return ActuatorCommand((thrust, thrust), (alpha, alpha), (beta, beta))


def airborne(altitude: float = 10.0, **changes: object) -> InitialState:
    return dataclasses.replace(InitialState(position_m=(0.0, 0.0, -altitude)), **changes)


# --- falling and the ground ----------------------------------------------------------------

def test_disarmed_vehicle_falls_at_g_and_stops_on_the_ground(airframe: Airframe) -> None:
    no_drag = dataclasses.replace(Effects(), drag=False)
    plant = Plant(airframe, SimConfig(effects=no_drag, initial=airborne(10.0)), seed=0)
    assert not plant.state.on_ground
    plant.step(1000)
    s = plant.state
    assert s.position[2] == pytest.approx(-10.0 + 0.5 * G, abs=1e-9)
    assert s.velocity[2] == pytest.approx(G, abs=1e-9)
    deepest = -math.inf
    for _ in range(2500):
        plant.step()
        deepest = max(deepest, plant.state.position[2])
    s = plant.state
    assert deepest <= 0.0
    assert s.on_ground
    assert s.position[2] == 0.0
    assert np.allclose(s.velocity, 0.0, atol=1e-9)


def test_free_fall_is_exactly_g_without_drag(airframe: Airframe) -> None:
    plant = Plant(airframe, SimConfig.ideal(initial=airborne(10.0)), seed=0)
    plant.step(1000)
    assert plant.state.position[2] == pytest.approx(-10.0 + 0.5 * G, abs=1e-9)
    assert plant.state.velocity[2] == pytest.approx(G, abs=1e-9)


def test_vehicle_starts_on_the_ground_and_cannot_sink(airframe: Airframe) -> None:
    plant = Plant(airframe, SimConfig(), seed=0)
    assert plant.state.on_ground
    plant.step(1000)
    assert plant.state.position[2] == 0.0 and plant.state.on_ground
    # thrown at the ground at 20 m/s from 1 mm above it
    start = plant.state
    start.position = np.array([0.0, 0.0, -1e-3])
    start.velocity = np.array([0.0, 0.0, 20.0])
    plant.set_state(start)
    for _ in range(200):
        plant.step()
        assert plant.state.position[2] <= 0.0
    assert plant.state.velocity[2] == 0.0


def test_thrust_above_weight_lifts_off(airframe: Airframe) -> None:
    plant = Plant(airframe, SimConfig(), seed=0)
    plant.set_command(hold(0.6 * airframe.weight))
    plant.step(1000)
    s = plant.state
    assert not s.on_ground
    assert s.position[2] < -0.05


def test_ground_friction_stops_a_sliding_vehicle(airframe: Airframe) -> None:
    mu = 0.5
    config = SimConfig.ideal(effects=Effects(actuator_dynamics=False, gyroscopic=False,
                                             reaction=False, drag=False, wind=False,
                                             disturbance=False, ground=True),
                             initial=InitialState(velocity_m_s=(2.0, 0.0, 0.0)))
    plant = Plant(airframe, config, seed=0)
    plant.step(600)
    s = plant.state
    assert s.velocity[0] == 0.0
    assert s.position[0] == pytest.approx(2.0 ** 2 / (2 * mu * G), rel=1e-2)


def test_a_tilted_start_on_the_ground_stands_on_a_pad_sloped_to_it(airframe: Airframe) -> None:
    tilted = InitialState(attitude_rad=(math.radians(25.0), math.radians(-5.0), 1.0))
    plant = Plant(airframe, SimConfig(initial=tilted), seed=0)
    plant.set_command(hold(0.3 * airframe.weight))
    plant.step(1000)
    s = plant.vehicle_state()
    assert plant.on_ground
    assert s.attitude[0:2] == pytest.approx((math.radians(25.0), math.radians(-5.0)), abs=1e-4)


def test_a_vehicle_set_down_tilted_on_flat_ground_falls_level_on_its_gear(
        airframe: Airframe) -> None:
    # what the pad above is not: 2 cm above the ground, the vehicle lands on flat ground
    dropped = InitialState(position_m=(0.0, 0.0, -0.02),
                           attitude_rad=(math.radians(15.0), math.radians(-7.0), 1.0))
    plant = Plant(airframe, SimConfig(initial=dropped), seed=0)
    plant.step(1500)
    s = plant.vehicle_state()
    assert plant.on_ground
    assert max(abs(a) for a in s.attitude[0:2]) < math.radians(0.05)
    assert max(abs(w) for w in s.rates[0:2]) < 1e-3


def test_the_start_pad_is_left_behind_at_lift_off(airframe: Airframe) -> None:
    tilted = InitialState(attitude_rad=(math.radians(10.0), 0.0, 0.0))
    plant = Plant(airframe, SimConfig(initial=tilted), seed=0)
    plant.set_command(hold(0.6 * airframe.weight))
    plant.step(300)
    assert not plant.on_ground
    plant.set_command(hold(0.0))
    plant.step(1500)
    s = plant.vehicle_state()
    assert plant.on_ground
    assert max(abs(a) for a in s.attitude[0:2]) < math.radians(0.05)


# --- hover trim ------------------------------------------------------------------------------

def test_level_hover_trim_holds_altitude(airframe: Airframe) -> None:
    plant = Plant(airframe, SimConfig.ideal(initial=airborne(5.0)), seed=0)
    plant.set_command(hold(airframe.weight / 2))
    for _ in range(1000):
        plant.step()
        assert abs(plant.state.position[2] + 5.0) < 0.05
    assert np.allclose(plant.state.velocity, 0.0, atol=1e-9)


@pytest.mark.parametrize("pitch_deg", [30.0, 45.0, 60.0])
def test_pitched_hover_trim_holds_pose(airframe: Airframe, pitch_deg: float) -> None:
    pitch = math.radians(pitch_deg)
    trim = hover_trim(airframe, 0.0, pitch)
    assert trim.feasible
    plant = Plant(airframe, SimConfig.ideal(initial=airborne(5.0, attitude_rad=(0.0, pitch,
                                                                               0.0))), seed=0)
    plant.set_command(trim.command)
    for _ in range(1000):
        plant.step()
        s = plant.state
        assert np.linalg.norm(s.position - [0.0, 0.0, -5.0]) < 0.05
    assert s.attitude[1] == pytest.approx(pitch, abs=1e-6)
    assert np.allclose(s.rates, 0.0, atol=1e-6)


def test_thesis_table_trim_holds_with_out_of_range_thrust() -> None:
    """Table 1 pivots need hundreds of newtons (README, Hover trim); the geometry still balances."""
    airframe = load_airframe("thesis_table")
    pitch = math.radians(30.0)
    trim = hover_trim(airframe, 0.0, pitch)
    assert not trim.feasible
    assert max(trim.command.thrust) > 100.0
    plant = Plant(airframe, SimConfig.ideal(), seed=0)
    c = trim.command
    plant.set_state(PlantState(position=np.array([0.0, 0.0, -5.0]),
                               quaternion=np.array(euler_to_quaternion(0.0, pitch, 0.0)),
                               thrust=np.array(c.thrust), alpha=np.array(c.alpha),
                               beta=np.array(c.beta)))
    plant.step(1000)
    s = plant.state
    assert np.linalg.norm(s.position - [0.0, 0.0, -5.0]) < 0.05
    assert s.attitude[1] == pytest.approx(pitch, abs=1e-6)


# --- gyroscopic and reaction moments ------------------------------------------------------------

def spinning_state(airframe: Airframe, thrust: float = 30.0, **fields: object) -> PlantState:
    """Right fan spinning at `thrust`, left fan stopped, in the air."""
    return PlantState(position=np.array([0.0, 0.0, -5.0]), thrust=np.array([thrust, 0.0]),
                      **fields)


def test_tilting_a_spinning_fan_gives_the_predicted_gyroscopic_torque(airframe: Airframe) -> None:
    plant = Plant(airframe, SimConfig(), seed=0)
    w = math.sqrt(30.0 / airframe.k_t)
    tilt_rate = 2.0  # rad/s, right duct tilting forward
    loads = plant.wrench(spinning_state(airframe, alpha_rate=np.array([tilt_rate, 0.0])))
    # By hand: the right fan spins counter-clockwise seen from above, h = I_r w up (thesis +z).
    # Tilting forward turns h about thesis +y: dh/dt = alpha' y x h = I_r w alpha' (thesis +x,
    # FRD +x). The body feels -dh/dt: a left-wing-down (negative FRD) roll torque.
    expected = -airframe.rotor_inertia * w * tilt_rate
    assert expected == pytest.approx(-0.577, abs=1e-3)
    np.testing.assert_allclose(loads.torque["gyroscopic"], [expected, 0.0, 0.0], atol=1e-12)
    # the same torque drives the integrator's roll acceleration
    gyro_off = Plant(airframe, SimConfig(effects=dataclasses.replace(Effects(),
                                                                     gyroscopic=False)))
    state = spinning_state(airframe, alpha_rate=np.array([tilt_rate, 0.0]))
    dp = plant.accelerations(state)[1][0] - gyro_off.accelerations(state)[1][0]
    assert dp == pytest.approx(expected / airframe.ixx, rel=1e-12)


def test_body_rate_cross_term_of_a_spinning_fan(airframe: Airframe) -> None:
    plant = Plant(airframe, SimConfig(), seed=0)
    w = math.sqrt(30.0 / airframe.k_t)
    p = 1.5  # rad/s roll rate
    loads = plant.wrench(spinning_state(airframe, rates=np.array([p, 0.0, 0.0])))
    # h = I_r w (FRD -z); -omega x h = -(p x) x (-I_r w z) = -I_r w p (FRD y): nose down
    np.testing.assert_allclose(loads.torque["gyroscopic"],
                               [0.0, -airframe.rotor_inertia * w * p, 0.0], atol=1e-12)


def test_fan_spin_up_yaws_the_body_the_other_way(airframe: Airframe) -> None:
    plant = Plant(airframe, SimConfig(), seed=0)
    loads = plant.wrench(spinning_state(airframe), fan_accel=(1000.0, 0.0))
    # accelerating the counter-clockwise rotor pushes the body clockwise from above:
    # thesis -z torque, i.e. FRD +z (positive yaw)
    np.testing.assert_allclose(loads.torque["gyroscopic"],
                               [0.0, 0.0, airframe.rotor_inertia * 1000.0], atol=1e-12)


def test_tilt_impulse_changes_roll_rate_by_rotor_momentum(airframe: Airframe) -> None:
    """Integrated: tilting the spinning right fan by da changes p by -I_r w da / Ixx.

    Pivots at the centre of mass and no drag torque (l = c = 0), so only the gyroscopic
    moment can roll the body; total angular momentum R (I w + h) is conserved throughout.
    """
    thrust = 30.0
    da = math.radians(10.0)
    af = dataclasses.replace(airframe, l=0.0, s=0.0, h=0.0, c=0.0)
    inertia = np.diag([af.ixx, af.iyy, af.izz])
    w = math.sqrt(thrust / af.k_t)

    def momentum(s: PlantState) -> np.ndarray:
        axis = np.array(thrust_vector_frd(1.0, s.alpha[0], s.beta[0]))
        return rotation_matrix(s.quaternion) @ (inertia @ s.rates + af.rotor_inertia * w * axis)

    results = {}
    for gyro in (True, False):
        effects = Effects(actuator_dynamics=True, gyroscopic=gyro, reaction=False, drag=False,
                          wind=False, disturbance=False, ground=False)
        plant = Plant(af, SimConfig(effects=effects), seed=0)
        plant.set_state(spinning_state(airframe, thrust))
        l0 = momentum(plant.state)
        plant.set_command(ActuatorCommand((thrust, 0.0), (da, 0.0), (0.0, 0.0)))
        plant.step(100)  # the tilt is 96 % done; nutation (1.2 rad/s) has barely started
        results[gyro] = plant.state
        if gyro:
            plant.step(900)
            assert np.linalg.norm(momentum(plant.state) - l0) < 1e-4 * np.linalg.norm(l0)
    tilt = results[True].alpha[0]
    dp = results[True].rates[0] - results[False].rates[0]
    assert tilt == pytest.approx(da * (1 - math.exp(-0.1 / 0.03)), rel=0.02)
    assert results[False].rates[0] == 0.0
    assert dp == pytest.approx(-af.rotor_inertia * w * tilt / af.ixx, rel=0.01)


def test_duct_reaction_opposes_the_tilt_acceleration(airframe: Airframe) -> None:
    plant = Plant(airframe, SimConfig(), seed=0)
    loads = plant.wrench(PlantState(), alpha_accel=(100.0, 100.0), beta_accel=(50.0, 0.0))
    i_d = airframe.duct_inertia
    # alpha'' about thesis +y (FRD -y): body gets -I_d alpha'' there, FRD +y per duct;
    # beta'' tilts about thesis -x (FRD -x) at alpha = 0: body gets +I_d beta'' on FRD x
    np.testing.assert_allclose(loads.torque["reaction"], [i_d * 50.0, 2 * i_d * 100.0, 0.0],
                               atol=1e-12)


# --- actuators -------------------------------------------------------------------------------

def test_actuator_rate_and_range_limits_hold(airframe: Airframe) -> None:
    plant = Plant(airframe, SimConfig(initial=airborne(100.0)), seed=0)
    plant.set_command(ActuatorCommand((100.0, -5.0), (math.radians(200), -math.radians(200)),
                                      (math.radians(90), -math.radians(90))))
    cmd = plant.command
    assert cmd.thrust == (airframe.thrust.maximum, 0.0)
    assert cmd.alpha == (airframe.alpha.maximum, airframe.alpha.minimum)
    assert cmd.beta == (airframe.beta.maximum, airframe.beta.minimum)
    dt = plant.dt
    prev = plant.state
    peak_rate = 0.0
    for _ in range(1500):
        plant.step()
        s = plant.state
        for tilt, lim in ((s.alpha, airframe.alpha), (s.beta, airframe.beta)):
            assert np.all(tilt <= lim.maximum + 1e-12) and np.all(tilt >= lim.minimum - 1e-12)
        step = np.concatenate([s.alpha - prev.alpha, s.beta - prev.beta])
        assert np.all(np.abs(step) <= airframe.alpha.rate * dt + 1e-12)
        peak_rate = max(peak_rate, float(np.max(np.abs(step))) / dt)
        assert 0.0 <= s.thrust.min() and s.thrust.max() <= airframe.thrust.maximum
        prev = s
    assert peak_rate == pytest.approx(airframe.alpha.rate, rel=1e-9)  # the limit was active
    np.testing.assert_allclose(s.alpha, [airframe.alpha.maximum, airframe.alpha.minimum],
                               atol=1e-6)


def test_thrust_follows_a_first_order_lag(airframe: Airframe) -> None:
    plant = Plant(airframe, SimConfig(initial=airborne(100.0)), seed=0)
    plant.set_command(hold(10.0))
    tau = airframe.thrust.time_constant
    plant.step(round(tau / plant.dt))
    assert plant.state.thrust[0] == pytest.approx(10.0 * (1 - math.exp(-1.0)), rel=1e-9)
    assert plant.state.fan_speed[0] == pytest.approx(
        math.sqrt(plant.state.thrust[0] / airframe.k_t), rel=1e-12)


def test_non_finite_commands_are_refused(airframe: Airframe) -> None:
    plant = Plant(airframe, SimConfig(), seed=0)
    with pytest.raises(ValueError, match="finite"):
        plant.set_command(hold(math.nan))
    assert plant.command.thrust == (0.0, 0.0)


# --- conservation -----------------------------------------------------------------------------

def kinetic_energy_and_momentum(plant: Plant, h_body: np.ndarray) -> tuple[float, np.ndarray]:
    af = plant.airframe
    s = plant.state
    inertia = np.diag([af.ixx, af.iyy, af.izz])
    energy = 0.5 * s.rates @ inertia @ s.rates
    return float(energy), rotation_matrix(s.quaternion) @ (inertia @ s.rates + h_body)


def test_torque_free_spin_conserves_energy_and_momentum(airframe: Airframe) -> None:
    config = SimConfig.ideal(initial=airborne(100.0, rates_rad_s=(1.0, 2.0, -1.5)))
    plant = Plant(airframe, config, seed=0)
    e0, l0 = kinetic_energy_and_momentum(plant, np.zeros(3))
    plant.step(10_000)
    e1, l1 = kinetic_energy_and_momentum(plant, np.zeros(3))
    assert abs(e1 - e0) / e0 < 1e-6
    assert np.linalg.norm(l1 - l0) / np.linalg.norm(l0) < 1e-6
    assert abs(np.linalg.norm(plant.state.quaternion) - 1.0) < 1e-12
    assert not np.allclose(plant.state.rates, [1.0, 2.0, -1.5], atol=0.1)  # it tumbled


def test_spin_with_rotor_momentum_conserves_total_momentum(airframe: Airframe) -> None:
    """Fans pointing out along their pivot arms: no net force or torque, but 2 I_r w of
    stored momentum, so the body-rate cross term -omega x h acts (gyroscopic on)."""
    wide = ActuatorLimits(-math.radians(100), math.radians(100), airframe.beta.rate,
                          airframe.beta.time_constant)
    af = dataclasses.replace(airframe, c=0.0, s=0.0, h=0.0, beta=wide)
    effects = Effects(actuator_dynamics=False, gyroscopic=True, reaction=True, drag=False,
                      wind=False, disturbance=False, ground=False)
    plant = Plant(af, SimConfig(effects=effects), seed=0)
    thrust = 30.0
    plant.set_state(PlantState(position=np.array([0.0, 0.0, -100.0]),
                               rates=np.array([1.0, 2.0, -1.5]),
                               thrust=np.array([thrust, thrust]),
                               beta=np.array([-math.pi / 2, math.pi / 2])))
    loads = plant.wrench()
    np.testing.assert_allclose(loads.force["thrust"], 0.0, atol=1e-12)
    np.testing.assert_allclose(loads.torque["thrust"], 0.0, atol=1e-12)
    w = math.sqrt(thrust / af.k_t)
    h = np.array([0.0, 2 * af.rotor_inertia * w, 0.0])  # thesis -y = FRD +y, both rotors
    e0, l0 = kinetic_energy_and_momentum(plant, h)
    _, body0 = kinetic_energy_and_momentum(plant, np.zeros(3))
    plant.step(10_000)
    e1, l1 = kinetic_energy_and_momentum(plant, h)
    _, body1 = kinetic_energy_and_momentum(plant, np.zeros(3))
    assert abs(e1 - e0) / e0 < 1e-6
    assert np.linalg.norm(l1 - l0) / np.linalg.norm(l0) < 1e-6
    # the rotors exchange momentum with the body: the body's own momentum is not conserved
    assert np.linalg.norm(body1 - body0) > 0.1 * np.linalg.norm(h)


# --- drag, wind and disturbance ------------------------------------------------------------------

def test_wind_drags_a_vehicle_at_rest_downwind(airframe: Airframe) -> None:
    wind = WindConfig(mean_m_s=(5.0, 0.0, 0.0))
    plant = Plant(airframe, SimConfig(wind=wind, initial=airborne(10.0)), seed=0)
    k = plant.config.drag.quadratic_n_s2_m2[0]
    assert plant.wrench().force["drag"][0] == pytest.approx(k * 25.0)
    acc, _ = plant.accelerations()
    assert acc[0] == pytest.approx(k * 25.0 / airframe.mass)


def test_one_cosine_gust_shape() -> None:
    config = WindConfig(mean_m_s=(1.0, 0.0, 0.0),
                        gusts=(Gust(start_s=2.0, duration_s=1.0, amplitude_m_s=(0.0, 4.0, 0.0)),))
    wind = Wind(config, 0.01, np.random.default_rng(0))
    assert wind.at(1.0) == (1.0, 0.0, 0.0)
    assert wind.at(2.5) == pytest.approx((1.0, 4.0, 0.0))
    assert wind.at(2.25) == pytest.approx((1.0, 2.0, 0.0))


def test_dryden_turbulence_has_the_configured_intensity() -> None:
    sigma = (1.0, 0.5, 0.3)
    turb = TurbulenceConfig(sigma_m_s=sigma, length_m=(5.0, 5.0, 2.0), airspeed_m_s=10.0)
    wind = Wind(WindConfig(turbulence=turb), 0.005, np.random.default_rng(11))
    samples = np.array([wind.step(k * 0.005) for k in range(200_000)])
    np.testing.assert_allclose(samples.std(axis=0), sigma, rtol=0.1)
    again = Wind(WindConfig(turbulence=turb), 0.005, np.random.default_rng(11))
    assert [again.step(k * 0.005) for k in range(100)] == [tuple(s) for s in samples[:100]]
    # correlated over the time constant L/V = 0.5 s, not white
    u = samples[:, 0] - samples[:, 0].mean()
    lag = round(0.5 / 0.005)
    assert np.corrcoef(u[:-lag], u[lag:])[0, 1] == pytest.approx(math.exp(-1.0), abs=0.1)


def test_disturbance_is_a_sine_per_axis() -> None:
    config = DisturbanceConfig(torque_n_m=(0.2, 0.0, 0.0), force_n=(0.0, 0.0, 5.0),
                               frequency_rad_s=(1.0, 1.0, 1.0, 1.0, 1.0, 2.0),
                               phase_rad=(0.0, 0.0, 0.0, 0.0, 0.0, 0.5))
    torque, force = Disturbance(config).wrench(0.7)
    assert torque == pytest.approx((0.2 * math.sin(0.7), 0.0, 0.0))
    assert force == pytest.approx((0.0, 0.0, 5.0 * math.sin(1.4 + 0.5)))
    assert Disturbance(config, enabled=False).wrench(0.7) == ((0.0,) * 3, (0.0,) * 3)


def test_disturbance_force_moves_the_plant(airframe: Airframe) -> None:
    config = SimConfig.ideal(effects=dataclasses.replace(SimConfig.ideal().effects,
                                                         disturbance=True),
                             disturbance=DisturbanceConfig(force_n=(6.5, 0.0, 0.0),
                                                           frequency_rad_s=(0.0,) * 6,
                                                           phase_rad=(math.pi / 2,) * 6),
                             initial=airborne(10.0))
    plant = Plant(airframe, config, seed=0)
    plant.set_command(hold(airframe.weight / 2))
    plant.step(1000)
    assert plant.state.position[0] == pytest.approx(0.5 * 1.0 * 1.0, rel=1e-9)


# --- sensors -----------------------------------------------------------------------------------

def test_sensor_noise_is_seeded_and_has_the_configured_std(airframe: Airframe) -> None:
    config = SensorConfig(attitude_noise_rad=0.01, rate_noise_rad_s=0.02, position_noise_m=0.05,
                          velocity_noise_m_s=0.1, position_bias_m=(0.3, 0.0, 0.0))
    truth = Plant(airframe, SimConfig.ideal(initial=airborne(3.0))).vehicle_state()
    a = Sensors(config, np.random.default_rng(5))
    b = Sensors(config, np.random.default_rng(5))
    c = Sensors(config, np.random.default_rng(6))
    xa = [a.measure(truth) for _ in range(20_000)]
    xb = [b.measure(truth) for _ in range(200)]
    assert xa[:200] == xb
    assert c.measure(truth) != xa[0]
    pos = np.array([m.position for m in xa])
    att = np.array([m.attitude for m in xa])
    rates = np.array([m.rates for m in xa])
    vel = np.array([m.velocity for m in xa])
    np.testing.assert_allclose(pos.std(axis=0), 0.05, rtol=0.03)
    np.testing.assert_allclose(att.std(axis=0), 0.01, rtol=0.03)
    np.testing.assert_allclose(rates.std(axis=0), 0.02, rtol=0.03)
    np.testing.assert_allclose(vel.std(axis=0), 0.1, rtol=0.03)
    np.testing.assert_allclose(pos.mean(axis=0), [0.3, 0.0, -3.0], atol=0.002)


def test_noise_drawn_in_blocks_is_the_noise_drawn_one_sample_at_a_time(
        airframe: Airframe) -> None:
    from sitl.sensors import NOISE_BLOCK
    config = SensorConfig(attitude_noise_rad=0.01, rate_noise_rad_s=0.02, position_noise_m=0.05,
                          velocity_noise_m_s=0.1, rate_bias_rad_s=(0.01, 0.0, -0.02))
    truth = Plant(airframe, SimConfig.ideal(initial=airborne(3.0))).vehicle_state()
    sensors = Sensors(config, np.random.default_rng(11))
    rng = np.random.default_rng(11)  # the per-sample formula: bias + std * N(0, 1) of 12
    std = np.repeat([0.01, 0.02, 0.05, 0.1], 3)
    bias = np.array([0.0, 0.0, 0.0, 0.01, 0.0, -0.02, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    for _ in range(NOISE_BLOCK + 3):  # across a block boundary
        e = bias + std * rng.standard_normal(12)
        m = sensors.corrupt(truth)
        assert m.position == tuple(float(truth.position[i] + e[6 + i]) for i in range(3))
        assert m.velocity == tuple(float(truth.velocity[i] + e[9 + i]) for i in range(3))
        assert m.rates == tuple(float(truth.rates[i] + e[3 + i]) for i in range(3))


def test_sensor_latency_delays_by_the_configured_time(airframe: Airframe) -> None:
    latency = 0.02
    config = SimConfig.ideal(sensors=SensorConfig(latency_s=latency), initial=airborne(10.0))
    plant = Plant(airframe, config, seed=0)
    for _ in range(100):
        plant.step()
        m = plant.measure()
        # the first sample is taken after the first step
        assert m.t == pytest.approx(max(plant.dt, plant.t - latency), abs=1e-9)
    truth_then = None
    for k in range(40):
        plant.step()
        if k == 19:
            truth_then = plant.vehicle_state()
        m = plant.measure()
    assert m == truth_then  # no noise: the sample of 20 steps ago, unchanged


def test_same_seed_gives_the_same_flight(airframe: Airframe) -> None:
    turb = TurbulenceConfig(sigma_m_s=(1.0, 1.0, 0.5))
    config = SimConfig(wind=WindConfig(turbulence=turb), initial=airborne(10.0),
                       sensors=SensorConfig(attitude_noise_rad=0.01))
    runs = []
    for seed in (4, 4, 5):
        plant = Plant(airframe, config, seed=seed)
        plant.set_command(hold(airframe.weight / 2))
        plant.step(500)
        runs.append((plant.state.position.tolist(), plant.measure()))
    assert runs[0] == runs[1]
    assert runs[0] != runs[2]


# --- scenario parsing ----------------------------------------------------------------------------

def test_sim_block_is_parsed_with_units(tmp_path: Path) -> None:
    path = tmp_path / "mission.yaml"
    path.write_text("""
name: test
sim:
  rate_hz: 500
  seed: 3
  effects: {gyroscopic: false}
  wind:
    mean_m_s: [1, 2, 0]
    gusts: [{start_s: 1, duration_s: 2, amplitude_m_s: 3}]
    turbulence: {sigma_m_s: 0.5, airspeed_m_s: 4}
  disturbance: {torque_n_m: 0.2, force_n: [5, 5, 5], phase_deg: 90}
  sensors: {attitude_noise_deg: 0.5, latency_s: 0.01, rate_bias_deg_s: [1, 0, 0]}
  ground: {friction: 0.8}
initial:
  position_m: [1, 2, -3]
  attitude_deg: [0, 30, 90]
""")
    c = SimConfig.from_mission(path)
    assert c.dt == pytest.approx(0.002) and c.seed == 3
    assert not c.effects.gyroscopic and c.effects.reaction
    assert c.wind.gusts[0].amplitude_m_s == (3.0, 3.0, 3.0)
    assert c.wind.turbulence.sigma_m_s == (0.5, 0.5, 0.5)
    assert c.disturbance.torque_n_m == (0.2, 0.2, 0.2)
    assert c.disturbance.phase_rad == pytest.approx((math.pi / 2,) * 6)
    assert c.sensors.attitude_noise_rad == pytest.approx(math.radians(0.5))
    assert c.sensors.rate_bias_rad_s[0] == pytest.approx(math.radians(1.0))
    assert c.initial.attitude_rad == pytest.approx((0.0, math.radians(30), math.radians(90)))
    plant = Plant(load_airframe("default"), c)
    assert not plant.state.on_ground
    assert plant.vehicle_state().attitude == pytest.approx(c.initial.attitude_rad)
    assert SimConfig.from_dict(None) == dataclasses.replace(SimConfig(), source="(dict)")


@pytest.mark.parametrize("sim, initial, field", [
    ({"effects": {"gyroscopc": True}}, None, "sim.effects.gyroscopc"),
    ({"sensors": {"latency_s": "soon"}}, None, "sim.sensors.latency_s"),
    ({"wind": {"gusts": [{"start_s": 1, "duration_s": 0, "amplitude_m_s": 1}]}}, None,
     "sim.wind.gusts[0].duration_s"),
    ({"disturbance": {"force_n": [1, 2]}}, None, "sim.disturbance.force_n"),
    ({"rate_hz": 10}, None, "sim.rate_hz"),
    ({"effects": {"drag": "yes"}}, None, "sim.effects.drag"),
    ({"winds": {}}, None, "sim.winds"),
    (None, {"position_m": [0, 0, 2]}, "initial.position_m[2]"),
    (None, {"attitude_deg": [0, 0, "x"]}, "initial.attitude_deg[2]"),
])
def test_config_errors_name_the_field(sim: object, initial: object, field: str) -> None:
    with pytest.raises(ConfigError) as err:
        SimConfig.from_dict(sim, initial, "m.yaml")
    assert err.value.field == field
    assert str(err.value).startswith(f"m.yaml: {field}: ")


def test_mission_file_errors_name_the_file(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text("sim:\n  sensors:\n    attitude_noise_deg: -1\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: sim\.sensors\.attitude_noise_deg"):
        SimConfig.from_mission(path)
