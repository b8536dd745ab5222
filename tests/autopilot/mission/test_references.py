"""References: analytic derivatives against finite differences, continuity across segments."""

import math

import numpy as np
import pytest

from autopilot.mission.references import Helix, Pose, Trajectory, Transition, hold, waypoints


def series(traj, t):
    refs = [traj.update(x) for x in t]
    return {k: np.array([getattr(r, k) for r in refs]) for k in
            ("position", "velocity", "acceleration", "attitude", "attitude_rate", "attitude_acc")}


def check_derivatives(traj, t0, t1, atol=3e-3):
    # central differences err by about dt * (jerk jump) at a segment end, about 2e-3 here
    t = np.linspace(t0, t1, 4001)
    s = series(traj, t)
    dt = t[1] - t[0]
    for x, dx in (("position", "velocity"), ("velocity", "acceleration"),
                  ("attitude_rate", "attitude_acc")):
        fd = np.gradient(s[x], dt, axis=0)[2:-2]
        assert np.allclose(fd, s[dx][2:-2], atol=atol), (x, np.abs(fd - s[dx][2:-2]).max())
    att = np.unwrap(s["attitude"], axis=0)
    fd = np.gradient(att, dt, axis=0)[2:-2]
    assert np.allclose(fd, s["attitude_rate"][2:-2], atol=atol)


def test_transition_derivatives_and_endpoints():
    a = Pose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    b = Pose((1.0, -2.0, -3.0), (0.2, math.radians(30), 1.0))
    traj = Trajectory([Transition(a, b, 4.0, 1.0)])
    check_derivatives(traj, 0.0, 5.0)
    end = traj.update(5.0)
    assert np.allclose(end.position, b.position) and np.allclose(end.attitude, b.attitude)
    assert np.allclose(end.velocity, 0.0) and np.allclose(traj.update(0.0).acceleration, 0.0)


def test_yaw_transition_goes_the_short_way():
    a = Pose((0, 0, 0), (0.0, 0.0, math.radians(170)))
    b = Pose((0, 0, 0), (0.0, 0.0, math.radians(-170)))
    traj = Trajectory([Transition(a, b, 2.0)])
    yaws = np.unwrap([traj.update(t).attitude[2] for t in np.linspace(0, 2, 101)])
    assert abs(yaws[-1] - yaws[0]) == pytest.approx(math.radians(20))
    assert all(-math.pi < traj.update(t).attitude[2] <= math.pi for t in np.linspace(0, 2, 11))


@pytest.mark.parametrize("ramp", [0.0, 5.0])
def test_helix_derivatives(ramp):
    h = Helix((0.0, 0.0, -2.0), 1.0, 0.4, 0.1, (0.0, 0.1, 0.0), 20.0, True, ramp)
    check_derivatives(Trajectory([h]), 0.0, 20.0)
    if ramp:
        assert np.allclose(h.at(0.0).velocity, 0.0)
        assert np.allclose(h.at(20.0).velocity, 0.0)  # ends at rest for the next segment
        assert np.allclose(h.at(0.0).position, h.start_position())
        # full rate in between: 0.4 rad/s on a 1 m radius
        assert np.linalg.norm(h.at(10.0).velocity[:2]) == pytest.approx(0.4)


def test_thesis_helix_shape():
    # thesis: X = cos 0.1t, Y = sin 0.1t (west), Z = 0.1t (up); NED east = -Y, down = -Z
    h = Helix((0.0, 0.0, 0.0), 1.0, 0.1, 0.1, (0.0, 0.0, 0.0), 60.0, counter_clockwise=True)
    t = 7.0
    assert np.allclose(h.at(t).position, (math.cos(0.1 * t), -math.sin(0.1 * t), -0.1 * t))


def test_waypoint_chain_is_continuous_and_indexed():
    start = Pose((0.0, 0.0, -2.0), (0.0, 0.0, 0.0))
    wps = [Pose((2.0, 0.0, -2.0), (0.0, 0.0, 0.5)), Pose((2.0, 2.0, -3.0), (0.1, 0.2, 1.0))]
    traj = Trajectory([hold(start, 1.0)] + waypoints(start, wps, 3.0, 1.0))
    check_derivatives(traj, 0.0, traj.t_end)
    assert traj.update(0.5).segment == 0 and traj.update(2.0).segment == 1
    assert traj.update(traj.t_end).segment == 2
    assert np.allclose(traj.update(traj.t_end).position, wps[-1].position)
