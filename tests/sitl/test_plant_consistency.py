"""The SITL plant against the thesis control model (one model checked against the other).

With actuator dynamics, gyroscopic and reaction moments, drag, ground and noise off, the
plant's NED/FRD accelerations converted to the thesis frame must equal
M^-1 (R_f N u + d - C q' - G) of :mod:`autopilot.control.model`, thesis (3.49), to 1e-9.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.control.model import ControlModel
from autopilot.frames import euler_rates_to_body_rates, euler_to_quaternion, flip
from autopilot.vehicle.airframe import load_airframe
from sitl.plant import Plant
from sitl.plant_state import PlantState, rotation_matrix
from sitl.scenario import SimConfig

AIRFRAMES = ("default", "thesis_table")
N_SAMPLES = 200


def euler_matrix(phi: float, theta: float) -> np.ndarray:
    """J of thesis (3.18): body rates = J q_r'."""
    sp, cp, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    return np.array([[1.0, 0.0, -st], [0.0, cp, sp * ct], [0.0, -sp, cp * ct]])


def euler_matrix_rate(phi: float, theta: float, dphi: float, dtheta: float) -> np.ndarray:
    """J' = dJ/dphi phi' + dJ/dtheta theta'."""
    sp, cp, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    d_phi = np.array([[0.0, 0.0, 0.0], [0.0, -sp, cp * ct], [0.0, -cp, -sp * ct]])
    d_theta = np.array([[0.0, 0.0, -ct], [0.0, 0.0, -sp * st], [0.0, 0.0, -cp * st]])
    return d_phi * dphi + d_theta * dtheta


def inverse_map(f: np.ndarray) -> tuple[float, float, float]:
    """T, alpha, beta of one duct's thesis-body thrust vector (alpha tilts it forward)."""
    return (float(np.linalg.norm(f)), math.atan2(f[0], f[2]),
            math.atan2(f[1], math.hypot(f[0], f[2])))


def random_case(rng: np.random.Generator) -> tuple[list[float], ...]:
    """Thesis q, q', u, d away from the Euler singularity."""
    q = [rng.uniform(-math.pi, math.pi), rng.uniform(-1.3, 1.3), rng.uniform(-math.pi, math.pi),
         *rng.uniform(-20.0, 20.0, 3)]
    qdot = [*rng.normal(0.0, 1.5, 3), *rng.normal(0.0, 3.0, 3)]
    u = list(rng.normal(0.0, 20.0, 6))
    d = [*rng.normal(0.0, 2.0, 3), *rng.normal(0.0, 10.0, 3)]
    return q, qdot, u, d


def plant_state_of(q: list[float], qdot: list[float], u: list[float]) -> PlantState:
    """NED/FRD plant state with the duct states that realise the thesis input u."""
    phi, theta, psi = q[0], q[1], q[2]
    rates = euler_rates_to_body_rates((phi, theta, psi), (qdot[0], qdot[1], qdot[2]))
    # u = [F1x, F2x, F1z, F2z, F1y, F2y] (3.54)-(3.59)
    ducts = [inverse_map(np.array([u[0], u[4], u[2]])), inverse_map(np.array([u[1], u[5], u[3]]))]
    return PlantState(
        t=0.0,
        position=np.array(flip((q[3], q[4], q[5]))),
        velocity=np.array(flip((qdot[3], qdot[4], qdot[5]))),
        quaternion=np.array(euler_to_quaternion(phi, -theta, -psi)),
        rates=np.array(flip(rates)),
        thrust=np.array([ducts[0][0], ducts[1][0]]),
        alpha=np.array([ducts[0][1], ducts[1][1]]),
        beta=np.array([ducts[0][2], ducts[1][2]]),
    )


def plant_qddot(plant: Plant, q: list[float], qdot: list[float], u: list[float],
                d: list[float]) -> np.ndarray:
    """Plant accelerations at thesis (q, q', u, d), converted to thesis q''."""
    state = plant_state_of(q, qdot, u)
    acc_ned, dw_frd = plant.accelerations(
        state, disturbance=(flip((d[0], d[1], d[2])), flip((d[3], d[4], d[5]))))
    dw = np.array(flip(tuple(dw_frd)))
    qr_dot = np.array(qdot[:3])
    # w = J q_r'  ->  q_r'' = J^-1 (w' - J' q_r')
    qr_ddot = np.linalg.solve(euler_matrix(q[0], q[1]),
                              dw - euler_matrix_rate(q[0], q[1], qdot[0], qdot[1]) @ qr_dot)
    return np.concatenate([qr_ddot, flip(tuple(acc_ned))])


@pytest.mark.parametrize("name", AIRFRAMES)
def test_plant_matches_control_model_with_extras_off(name: str) -> None:
    airframe = load_airframe(name)
    plant = Plant(airframe, SimConfig.ideal(), seed=1)
    model = ControlModel(airframe)
    rng = np.random.default_rng(20240611)
    worst = 0.0
    for _ in range(N_SAMPLES):
        q, qdot, u, d = random_case(rng)
        expected = np.array(model.accelerations(q, qdot, u, d))
        got = plant_qddot(plant, q, qdot, u, d)
        np.testing.assert_allclose(got, expected, rtol=0.0, atol=1e-9,
                                   err_msg=f"{name}: q={q} qdot={qdot} u={u} d={d}")
        worst = max(worst, float(np.max(np.abs(expected))))
    assert worst > 10.0  # the cases exercise sizeable accelerations


def test_extras_break_the_agreement() -> None:
    """With the gyroscopic and reaction moments on, the plant must differ from the model."""
    airframe = load_airframe("default")
    plant = Plant(airframe, SimConfig.ideal(effects=SimConfig().effects), seed=1)
    model = ControlModel(airframe)
    q, qdot, u, d = random_case(np.random.default_rng(3))
    state = plant_state_of(q, qdot, u)
    state.alpha_rate = np.array([1.0, -0.5])
    acc_ned, dw = plant.accelerations(state, disturbance=((0.0,) * 3, (0.0,) * 3),
                                      wind_ned=(0.0, 0.0, 0.0))
    ideal = Plant(airframe, SimConfig.ideal(), seed=1)
    acc0, dw0 = ideal.accelerations(state, disturbance=((0.0,) * 3, (0.0,) * 3))
    assert np.max(np.abs(dw - dw0)) > 1e-2
    expected = np.array(model.accelerations(q, qdot, u))
    assert np.max(np.abs(plant_qddot(ideal, q, qdot, u, [0.0] * 6) - expected)) < 1e-9


@pytest.mark.parametrize("name", AIRFRAMES)
def test_hot_path_matches_load_breakdown_with_every_effect(name: str) -> None:
    """The integrator's float-math derivative against the separately derived numpy loads."""
    airframe = load_airframe(name)
    plant = Plant(airframe, SimConfig(), seed=2)
    rng = np.random.default_rng(7)
    inertia = np.diag([airframe.ixx, airframe.iyy, airframe.izz])
    for _ in range(50):
        quat = rng.normal(size=4)
        state = PlantState(
            t=rng.uniform(0.0, 10.0),
            velocity=rng.normal(0.0, 5.0, 3),
            quaternion=quat / np.linalg.norm(quat),
            rates=rng.normal(0.0, 2.0, 3),
            thrust=rng.uniform(1.0, 60.0, 2),
            alpha=rng.uniform(-1.5, 1.5, 2),
            beta=rng.uniform(-1.0, 1.0, 2),
            thrust_rate=rng.normal(0.0, 100.0, 2),
            alpha_rate=rng.normal(0.0, 3.0, 2),
            beta_rate=rng.normal(0.0, 3.0, 2),
        )
        kwargs = dict(disturbance=(tuple(rng.normal(0, 1, 3)), tuple(rng.normal(0, 5, 3))),
                      wind_ned=tuple(rng.normal(0.0, 4.0, 3)),
                      alpha_accel=tuple(rng.normal(0.0, 50.0, 2)),
                      beta_accel=tuple(rng.normal(0.0, 50.0, 2)))
        acc, dw = plant.accelerations(state, **kwargs)
        loads = plant.wrench(state, **kwargs)
        rot = rotation_matrix(state.quaternion)
        w = state.rates
        np.testing.assert_allclose(airframe.mass * acc, rot @ loads.total_force, atol=1e-9)
        np.testing.assert_allclose(inertia @ dw + np.cross(w, inertia @ w), loads.total_torque,
                                   atol=1e-9)
        assert np.linalg.norm(loads.torque["gyroscopic"]) > 1e-3
        assert np.linalg.norm(loads.torque["reaction"]) > 1e-3
        assert np.linalg.norm(loads.force["drag"]) > 1e-3
