"""Frame conversions: both directions, signs, and the Euler-rate map J."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from property_budget import examples

from autopilot.control.model import rotation
from autopilot.frames import (
    body_rates_to_euler_rates,
    euler_rates_to_body_rates,
    euler_to_quaternion,
    flip,
    quaternion_to_euler,
    reference_to_thesis,
    state_to_thesis,
    thesis_to_reference,
    thesis_to_state,
    thrust_vector_frd,
    wrap_angle,
)
from autopilot.types import Reference, VehicleState

finite = st.floats(-50, 50, allow_nan=False)
angle = st.floats(-3.1, 3.1)
pitch = st.floats(-1.4, 1.4)
vec3 = st.tuples(finite, finite, finite)


@settings(max_examples=examples(200), deadline=None)
@given(vec3, vec3, st.tuples(angle, pitch, angle), vec3)
def test_state_round_trip(pos, vel, att, rates):
    s = VehicleState(1.5, pos, vel, att, rates)
    q, qdot = state_to_thesis(s)
    back = thesis_to_state(1.5, q, qdot)
    assert np.allclose(back.position, pos) and np.allclose(back.velocity, vel)
    assert np.allclose(back.rates, rates, atol=1e-9)
    for a, b in zip(back.attitude, att, strict=True):
        assert abs(wrap_angle(a - b)) < 1e-12


@settings(max_examples=100, deadline=None)
@given(vec3, vec3, st.tuples(angle, pitch, angle), vec3)
def test_reference_round_trip(p, v, a, da):
    ref = Reference(p, v, (1.0, 2.0, 3.0), a, da, (0.1, 0.2, 0.3), segment=3)
    back = thesis_to_reference(*reference_to_thesis(ref), segment=3)
    assert back == ref


def test_signs_of_the_180_degree_rotation_about_x():
    # 2 m up, moving east, nose 30 deg up, yawed 10 deg right, pitching up
    s = VehicleState(0.0, (1.0, 2.0, -2.0), (0.0, 1.0, 0.0), (0.0, math.radians(30), 0.1),
                     (0.0, 0.5, 0.0))
    q, qdot = state_to_thesis(s)
    assert q[3:] == [1.0, -2.0, 2.0]  # thesis z up, y west
    assert q[1] == -math.radians(30) and q[2] == -0.1  # theta = -pitch, psi = -yaw
    assert qdot[4] == -1.0  # moving east is moving away from west
    assert math.isclose(qdot[1], -0.5)  # nose-up pitch rate is negative theta rate


def test_thesis_body_axes_point_where_the_frames_say():
    # Thesis R (3.5) maps inertial to body; thesis body z is up: at a 30 deg nose-up pitch
    # (theta = -30 deg) the body x axis must point up in the thesis inertial frame (Z > 0).
    r = np.array(rotation(0.0, -math.radians(30), 0.0))
    x_body_in_inertial = r.T @ [1.0, 0.0, 0.0]
    assert x_body_in_inertial[2] > 0.4
    # a thrust vector tilted forward by alpha = pitch stays vertical: FRD z component -T cos 0
    f = np.array(flip(tuple(r.T @ [math.sin(math.radians(30)), 0, math.cos(math.radians(30))])))
    assert np.allclose(f, [0.0, 0.0, -1.0])


@settings(max_examples=200, deadline=None)
@given(st.tuples(angle, pitch, angle), vec3)
def test_euler_rate_map_inverts(euler, rates):
    back = euler_rates_to_body_rates(euler, body_rates_to_euler_rates(euler, rates))
    assert np.allclose(back, rates, atol=1e-8 * (1 + max(map(abs, rates))) / math.cos(euler[1]))


def test_euler_rates_match_finite_difference_of_rotation():
    rng = np.random.default_rng(1)
    for _ in range(20):
        e = rng.uniform(-1, 1, 3)
        de = rng.uniform(-1, 1, 3)
        h = 1e-6
        r0 = np.array(rotation(*e))
        r1 = np.array(rotation(*(e + h * de)))
        # R is inertial->body: dR/dt = -[w]x R
        wx = -(r1 - r0) / h @ r0.T
        w = np.array([wx[2, 1], wx[0, 2], wx[1, 0]])
        assert np.allclose(w, euler_rates_to_body_rates(tuple(e), tuple(de)), atol=1e-5)


@settings(max_examples=200, deadline=None)
@given(st.tuples(angle, pitch, angle))
def test_quaternion_round_trip(att):
    back = quaternion_to_euler(euler_to_quaternion(*att))
    for a, b in zip(back, att, strict=True):
        assert abs(wrap_angle(a - b)) < 1e-9


def test_wrap_angle_range():
    for a in np.linspace(-20, 20, 401):
        w = wrap_angle(a)
        assert -math.pi < w <= math.pi
        assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-12)
    assert wrap_angle(math.pi) == math.pi and wrap_angle(-math.pi) == math.pi


def test_thrust_vector_frd():
    # untilted: straight up in body = -z FRD; beta > 0 tilts to the left = -y FRD
    assert np.allclose(thrust_vector_frd(10.0, 0.0, 0.0), (0, 0, -10))
    assert np.allclose(thrust_vector_frd(10.0, 0.0, math.pi / 2), (0, -10, 0))
    assert np.allclose(thrust_vector_frd(10.0, math.pi / 2, 0.0), (10, 0, 0))
