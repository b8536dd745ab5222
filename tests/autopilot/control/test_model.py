"""The control model: N against a direct torque sum, the inverse map, and the law's inverse."""

import math

import numpy as np
import pytest

from autopilot.control.allocation import join, split
from autopilot.control.model import ControlModel
from autopilot.types import ActuatorCommand
from autopilot.vehicle.airframe import load_airframe


@pytest.fixture(params=["default", "thesis_table"])
def model(request):
    return ControlModel(load_airframe(request.param))


def direct_wrench(af, cmd):
    """Torque sum(L_i x F_i) + fan drag torques and force sum(F_i), thesis body axes (3.32)."""
    pivots = [np.array([af.s, -af.l, af.h]), np.array([af.s, af.l, af.h])]
    spin = [-1.0, 1.0]  # right fan counter-clockwise, left clockwise (3.46)
    tau, force = np.zeros(3), np.zeros(3)
    for i in range(2):
        t, a, b = cmd.thrust[i], cmd.alpha[i], cmd.beta[i]
        f = t * np.array([math.sin(a) * math.cos(b), math.sin(b), math.cos(a) * math.cos(b)])
        tau += np.cross(pivots[i], f) + spin[i] * af.c * f
        force += f
    return np.concatenate([tau, force])


def test_input_matrix_equals_direct_torque_sum(model):
    rng = np.random.default_rng(7)
    for _ in range(200):
        cmd = ActuatorCommand(tuple(rng.uniform(0, 60, 2)), tuple(rng.uniform(-1.7, 1.7, 2)),
                              tuple(rng.uniform(-1.0, 1.0, 2)))
        u = join(cmd)
        assert np.allclose(model.N @ u, direct_wrench(model.airframe, cmd), atol=1e-12)


def test_inverse_map_round_trips():
    rng = np.random.default_rng(3)
    for _ in range(500):
        u = list(rng.normal(0, 30, 6))
        back = join(split(u))
        assert np.allclose(back, u, atol=1e-9)
    # tilts within the map's principal ranges come back unchanged
    cmd = ActuatorCommand((20.0, 5.0), (2.5, -0.3), (-1.2, 0.7))
    again = split(join(cmd))
    assert np.allclose(again.thrust, cmd.thrust) and np.allclose(again.alpha, cmd.alpha)
    assert np.allclose(again.beta, cmd.beta)


def test_virtual_input_realises_the_wanted_acceleration(model):
    rng = np.random.default_rng(11)
    for _ in range(100):
        q = list(rng.uniform(-1.2, 1.2, 6))
        qdot = list(rng.normal(0, 1, 6))
        nu = list(rng.normal(0, 3, 6))
        d = list(rng.normal(0, 1, 6))
        u = model.virtual_input(q, qdot, nu)
        # matrix form: u = N^-1 R_f^-1 (M nu + C q' + G) (4.23)
        m, c, g = model.mass_matrix(q), np.array(model.coriolis(q, qdot)), model.gravity_vector()
        u_mat = np.linalg.solve(model.rf(q) @ model.N, m @ nu + c + g)
        assert np.allclose(u, u_mat, rtol=1e-10, atol=1e-9)
        acc = model.accelerations(q, qdot, u, d)
        assert np.allclose(acc, np.array(nu) + np.linalg.solve(m, d), atol=1e-9)


def test_inv_mass_norm_matches_matrix_norm(model):
    rng = np.random.default_rng(5)
    for q in rng.uniform(-1.5, 1.5, (300, 6)):
        assert model.inv_mass_norm(list(q)) == pytest.approx(
            np.linalg.norm(np.linalg.inv(model.mass_matrix(list(q))), 2), rel=1e-10)
    level = [0.0] * 6  # diagonal M: the closed form's degenerate branch
    assert model.inv_mass_norm(level) == pytest.approx(1.0 / min(model.inertia))
