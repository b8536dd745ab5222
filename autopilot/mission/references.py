"""Reference trajectories: ``trajectory.update(t) -> Reference`` with analytic derivatives.

Segments are pieces of a mission over local time tau in [0, duration]: a minimum-jerk
transition between two poses, a hold, the thesis helix, and chains of 6-DOF waypoints. A
:class:`Trajectory` strings them together, each starting where the previous one ended, so the
reference is continuous in pose, velocity and acceleration wherever the pieces allow.
Frames: NED position, ZYX Euler angles (roll, pitch, yaw) with Euler-angle rates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from autopilot.frames import wrap_angle
from autopilot.types import ZERO3, Reference, Vec3

GROUND_CLEARANCE_M = 0.05  # m: a reference this close to the ground means ground contact

@dataclass(frozen=True)
class Pose:
    """A position and an attitude."""

    position: Vec3  # m, NED
    attitude: Vec3  # rad, (roll, pitch, yaw)


def minimum_jerk(x: float) -> tuple[float, float, float]:
    """s(x) = 10x^3 - 15x^4 + 6x^5 and its first two derivatives, x clamped to [0, 1]."""
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, 0.0
    x2 = x * x
    return (x2 * x * (10.0 - 15.0 * x + 6.0 * x2),
            30.0 * x2 * (1.0 - 2.0 * x + x2),
            60.0 * x * (1.0 - 3.0 * x + 2.0 * x2))


class Segment(Protocol):
    """One piece of a trajectory in local time tau in [0, duration]."""

    duration: float  # s

    def at(self, tau: float) -> Reference:
        """Reference at local time tau [s]."""
        ...

    @property
    def end(self) -> Pose:
        """Pose at the end of the segment."""
        ...


class Transition:
    """Minimum-jerk move between two poses; yaw goes the short way round.

    Parameters
    ----------
    start, goal : Pose
    duration : float
        Transition time [s]; 0 gives a step (not flyable at high gains).
    hold : float
        Time to hold the goal after the transition [s].
    """

    def __init__(self, start: Pose, goal: Pose, duration: float, hold: float = 0.0) -> None:
        self.start = start
        self.goal = goal
        self.transition = max(duration, 0.0)
        self.duration = self.transition + max(hold, 0.0)
        d_att = [goal.attitude[i] - start.attitude[i] for i in range(3)]
        d_att[2] = wrap_angle(d_att[2])
        self._d_pos = [goal.position[i] - start.position[i] for i in range(3)]
        self._d_att = d_att

    @property
    def end(self) -> Pose:
        s = self.start
        return Pose(self.goal.position,
                    (s.attitude[0] + self._d_att[0], s.attitude[1] + self._d_att[1],
                     s.attitude[2] + self._d_att[2]))

    def at(self, tau: float) -> Reference:
        if self.transition <= 0.0:
            s, ds, dds = 1.0, 0.0, 0.0
        else:
            T = self.transition
            s, ds, dds = minimum_jerk(tau / T)
            ds, dds = ds / T, dds / (T * T)
        p0, a0 = self.start.position, self.start.attitude
        dp, da = self._d_pos, self._d_att
        return Reference(
            position=(p0[0] + s * dp[0], p0[1] + s * dp[1], p0[2] + s * dp[2]),
            velocity=(ds * dp[0], ds * dp[1], ds * dp[2]),
            acceleration=(dds * dp[0], dds * dp[1], dds * dp[2]),
            attitude=(a0[0] + s * da[0], a0[1] + s * da[1], wrap_angle(a0[2] + s * da[2])),
            attitude_rate=(ds * da[0], ds * da[1], ds * da[2]),
            attitude_acc=(dds * da[0], dds * da[1], dds * da[2]),
        )


def _ramp_integral(x: float) -> float:
    """Integral over [0, x] of the minimum-jerk profile (0.5 at x = 1)."""
    return x ** 4 * (2.5 - 3.0 * x + x * x)


class Helix:
    """Helix about a vertical axis at constant attitude; the thesis's is radius 1 m,
    0.1 rad/s, climbing 0.1 m/s, counter-clockwise seen from above (thesis 4.3.1).

    The phase rate ramps up and, at the end, down with a minimum-jerk profile over ``ramp``
    seconds, so a flown helix starts and ends at rest; ``ramp = 0`` is the thesis's (velocity
    step at t = 0).

    Parameters
    ----------
    center : Vec3
        NED point on the axis at the start height [m].
    radius : float [m]
    rate : float
        Angular rate about the axis [rad/s].
    climb : float
        Climb rate [m/s], positive up.
    attitude : Vec3
        Constant attitude held on the helix [rad].
    duration : float [s]
    counter_clockwise : bool
        Turn direction seen from above.
    ramp : float
        Phase-rate ramp-up time [s].
    """

    def __init__(self, center: Vec3, radius: float, rate: float, climb: float, attitude: Vec3,
                 duration: float, counter_clockwise: bool = True, ramp: float = 0.0) -> None:
        self.center = center
        self.radius = radius
        self.rate = rate
        self.climb = climb
        self.attitude = attitude
        self.duration = duration
        self.sign = -1.0 if counter_clockwise else 1.0  # NED y is east: ccw turns toward -y
        self.ramp = min(max(ramp, 0.0), 0.5 * duration)

    def start_position(self) -> Vec3:
        c = self.center
        return (c[0] + self.radius, c[1], c[2])

    def _phase(self, tau: float) -> tuple[float, float, float]:
        """Phase [rad] and its derivatives: ramp up, constant rate, ramp down."""
        w, tr, end = self.rate, self.ramp, self.duration
        if tr > 0.0 and tau < tr:
            x = max(tau, 0.0) / tr
            h, dh, _ = minimum_jerk(x)
            return w * tr * _ramp_integral(x), w * h, w * dh / tr
        if tr > 0.0 and tau > end - tr:
            x = max(end - tau, 0.0) / tr
            h, dh, _ = minimum_jerk(x)
            return w * (end - tr) - w * tr * _ramp_integral(x), w * h, -w * dh / tr
        return w * (tau - 0.5 * tr), w, 0.0

    @property
    def end(self) -> Pose:
        ref = self.at(self.duration)
        return Pose(ref.position, self.attitude)

    def at(self, tau: float) -> Reference:
        ph, dph, ddph = self._phase(tau)
        r, sg, c = self.radius, self.sign, self.center
        k = self.climb / self.rate if self.rate else 0.0  # m of climb per rad of phase
        cs, sn = math.cos(ph), math.sin(ph)
        return Reference(
            position=(c[0] + r * cs, c[1] + sg * r * sn, c[2] - k * ph),
            velocity=(-r * sn * dph, sg * r * cs * dph, -k * dph),
            acceleration=(-r * (cs * dph * dph + sn * ddph),
                          sg * r * (-sn * dph * dph + cs * ddph), -k * ddph),
            attitude=self.attitude,
        )


class Trajectory:
    """Segments flown one after the other; ``update(t)`` gives the reference at time t.

    Parameters
    ----------
    segments : list of Segment
    t0 : float
        Time at which the first segment starts [s].
    ground_down_m : float, optional
        NED down of the ground under the start [m]; references within ``GROUND_CLEARANCE_M``
        of it are marked ``near_ground`` (take-off and touchdown: ground contact).
    """

    def __init__(self, segments: list[Segment], t0: float = 0.0,
                 ground_down_m: float | None = None) -> None:
        if not segments:
            raise ValueError("a trajectory needs at least one segment")
        self.segments = segments
        self.starts = []
        t = t0
        for seg in segments:
            self.starts.append(t)
            t += seg.duration
        self.t0 = t0
        self.t_end = t
        self.ground_down_m = ground_down_m

    @property
    def duration(self) -> float:
        return self.t_end - self.t0

    def segment_index(self, t: float) -> int:
        for i in range(len(self.segments) - 1, -1, -1):
            if t >= self.starts[i]:
                return i
        return 0

    def update(self, t: float) -> Reference:
        i = self.segment_index(t)
        tau = min(max(t - self.starts[i], 0.0), self.segments[i].duration)
        ref = self.segments[i].at(tau)
        near = self.ground_down_m is not None and \
            ref.position[2] > self.ground_down_m - GROUND_CLEARANCE_M
        return Reference(ref.position, ref.velocity, ref.acceleration, ref.attitude,
                         ref.attitude_rate, ref.attitude_acc, segment=i, near_ground=near)


def hold(pose: Pose, duration: float) -> Transition:
    """A hold at a pose."""
    return Transition(pose, pose, 0.0, duration)


def waypoints(start: Pose, poses: list[Pose], transition: float, dwell: float) -> list[Transition]:
    """6-DOF waypoints: a minimum-jerk transition to each pose, then a dwell there."""
    out = []
    current = start
    for p in poses:
        seg = Transition(current, p, transition, dwell)
        out.append(seg)
        current = seg.end
    return out


__all__ = ["ZERO3", "Helix", "Pose", "Segment", "Trajectory", "Transition", "hold",
           "minimum_jerk", "waypoints"]
