"""Allocation on feasible and infeasible demands."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from property_budget import examples

from autopilot.control.allocation import allocate, feasible, hover_force
from autopilot.control.model import ControlModel
from autopilot.vehicle.airframe import load_airframe


@pytest.fixture(scope="module")
def model():
    return ControlModel(load_airframe("default"))


def wrench(model, tau, force):
    return model.wrench_to_input(list(tau) + list(force))


def test_feasible_demand_passes_through(model):
    u = wrench(model, (0.1, 0.05, -0.1), (2.0, -1.0, 60.0))
    a = allocate(u, model)
    assert not a.saturated and np.allclose(a.u, u)


def test_too_much_force_keeps_torque_and_scales_force(model):
    # 200 N upward is beyond two 60 N fans; the torque must be kept in full
    tau = (0.3, 0.2, -0.4)
    a = allocate(wrench(model, tau, (0.0, 0.0, 200.0)), model)
    assert a.saturated and a.torque_scale == 1.0 and 0.0 < a.force_scale < 1.0
    assert feasible(a.command, model.airframe)
    got = model.input_to_wrench(list(a.u))
    assert np.allclose(got[:3], tau, atol=1e-9)
    # the force kept lies between hover and the wanted force, as close to the limit as allowed
    assert model.airframe.weight < got[5] < 120.0
    assert max(a.command.thrust) > 0.99 * model.airframe.thrust.maximum


def test_impossible_torque_is_scaled_after_force(model):
    a = allocate(wrench(model, (0.0, 50.0, 0.0), (0.0, 0.0, model.airframe.weight)), model)
    assert a.saturated and a.force_scale == 0.0 and 0.0 <= a.torque_scale < 1.0
    assert feasible(a.command, model.airframe)
    got = model.input_to_wrench(list(a.u))
    assert got[1] > 0.5  # keeps as much pitch torque as the lateral tilts give (about 1.1 N m)
    assert np.allclose(got[3:], [0, 0, model.airframe.weight], atol=1e-6)


def test_ideal_allocation_never_limits(model):
    u = wrench(model, (0.0, 50.0, 0.0), (0.0, 0.0, 500.0))
    a = allocate(u, model, limits=False)
    assert not a.saturated and np.allclose(a.u, u)


def test_hover_force_at_pitch_is_weight_in_body_axes(model):
    f = hover_force(model, (0.0, -math.radians(30), 0.0))  # 30 deg nose up
    assert np.allclose(np.linalg.norm(f), model.airframe.weight)
    assert f[0] > 0  # weight carried partly along body x: ducts tilt forward


@settings(max_examples=examples(300), deadline=None)
@given(st.lists(st.floats(-300, 300), min_size=6, max_size=6),
       st.tuples(st.floats(-0.5, 0.5), st.floats(-1.2, 1.2), st.floats(-3, 3)))
def test_output_always_within_limits_and_finite(model, u, attitude):
    a = allocate(u, model, attitude)
    c = a.command
    assert all(math.isfinite(x) for x in c.thrust + c.alpha + c.beta)
    assert feasible(c, model.airframe) or a.torque_scale == 0.0
    lim = model.airframe
    assert all(lim.thrust.minimum <= t <= lim.thrust.maximum + 1e-9 for t in c.thrust)
