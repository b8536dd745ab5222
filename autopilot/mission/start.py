"""Where a mission is flown: from the pose the vehicle measures when it arms.

The ``start:`` key of a mission file (all optional)::

    start:
      frame: relative     # relative (default) or absolute
      yaw: absolute       # frame relative: absolute (default) or relative
      tolerance_m: 0.5    # frame absolute: refuse to arm farther than this from `initial` ...
      tolerance_deg: 10   # ... or with more yaw than this

``frame: relative``: the mission's positions are offsets from the measured start. The whole
reference is translated so that ``initial`` falls on the start position: north and east from
where the vehicle stands, down from the ground under it. With ``yaw: absolute`` headings stay
compass headings (NED yaw, 0 north), and the reference turns from the measured heading to the
mission's with a minimum-jerk blend over the first segment (the take-off), so the vehicle
leaves from where it stands facing where it faces. With ``yaw: relative`` the mission is also
turned about the start by the heading offset: ``initial``'s yaw falls on the measured heading
and every position and heading turns with it.

``frame: absolute``: the mission's coordinates are the flight controller's local NED as they
are, and the autopilot refuses to arm when the start is more than the tolerance away
(:func:`start_refusal`), naming the offset.

Default, relative position and absolute yaw, is what a PX4 or ArduPilot user expects: both take
off from where the vehicle stands (their local origin is wherever the estimator started, not the
take-off point), and a heading in a setpoint or mission item is a compass heading (MAV_FRAME
LOCAL_NED yaw; PX4 ``vehicle_local_position_setpoint.yaw``, ArduPilot ``CONDITION_YAW``
absolute angles).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.config import Section
from autopilot.frames import rotate_yaw, wrap_angle
from autopilot.mission.references import Pose, Trajectory, minimum_jerk
from autopilot.types import Reference, Vec3

FRAMES = ("relative", "absolute")
YAWS = ("absolute", "relative")
MIN_YAW_BLEND_S = 1.0  # s: the heading blend of a relative start lasts at least this


@dataclass(frozen=True)
class StartRule:
    """How a mission is placed at the measured start (module docstring)."""

    frame: str = "relative"  # relative: offsets from the start; absolute: pinned coordinates
    yaw: str = "absolute"  # frame relative: absolute compass headings or turned with the start
    tolerance_m: float = 0.5  # m, frame absolute: largest start distance from `initial`
    tolerance_deg: float = 10.0  # deg, frame absolute: largest start yaw from `initial`


def start_rule(sec: Section) -> StartRule:
    """The ``start:`` block of a mission (errors name the field)."""
    d = StartRule()
    rule = StartRule(
        frame=sec.string("frame", d.frame, choices=FRAMES),
        yaw=sec.string("yaw", d.yaw, choices=YAWS),
        tolerance_m=sec.number("tolerance_m", d.tolerance_m, minimum=0.0, maximum=1e4),
        tolerance_deg=sec.number("tolerance_deg", d.tolerance_deg, minimum=0.0, maximum=180.0))
    sec.done()
    return rule


@dataclass(frozen=True)
class StartOffset:
    """The measured start relative to the mission's ``initial``, in local NED."""

    north: float  # m
    east: float  # m
    down: float  # m
    yaw: float  # rad, wrapped to (-pi, pi]

    @classmethod
    def between(cls, initial: Pose, start: Pose) -> StartOffset:
        """Offset of ``start`` from ``initial``."""
        p, q = start.position, initial.position
        return cls(p[0] - q[0], p[1] - q[1], p[2] - q[2],
                   wrap_angle(start.attitude[2] - initial.attitude[2]))

    @property
    def distance_m(self) -> float:
        """Straight-line distance [m]."""
        return math.sqrt(self.north ** 2 + self.east ** 2 + self.down ** 2)

    def describe(self) -> str:
        """``2.50 m N, 0.00 m E, 0.00 m D and 40 deg yaw``."""
        n, e, d, y = (_rounded(v, digits) for v, digits in (
            (self.north, 2), (self.east, 2), (self.down, 2), (math.degrees(self.yaw), 0)))
        return f"{n} m N, {e} m E, {d} m D and {y} deg yaw"


def _rounded(value: float, digits: int) -> str:
    """``value`` with ``digits`` decimals, never ``-0.00``."""
    text = f"{value:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text


def start_refusal(rule: StartRule, initial: Pose, start: Pose) -> str | None:
    """Why the vehicle may not arm at ``start``, or None (always None for a relative frame)."""
    if rule.frame != "absolute":
        return None
    off = StartOffset.between(initial, start)
    if off.distance_m <= rule.tolerance_m and \
            abs(math.degrees(off.yaw)) <= rule.tolerance_deg:
        return None
    return (f"start is {off.describe()} from the mission's initial pose; the mission pins "
            f"absolute coordinates (start: frame absolute, tolerance {rule.tolerance_m:g} m / "
            f"{rule.tolerance_deg:g} deg): place the vehicle at initial, or fly it from where it "
            "stands with start: {frame: relative}")


class StartedTrajectory:
    """A mission's trajectory placed at the measured start (module docstring).

    Parameters
    ----------
    trajectory : Trajectory
        The mission's reference, in the mission's own coordinates.
    initial : Pose
        The mission's ``initial`` pose.
    start : Pose
        The pose measured at arming (local NED).
    rule : StartRule
    """

    def __init__(self, trajectory: Trajectory, initial: Pose, start: Pose,
                 rule: StartRule) -> None:
        self.trajectory = trajectory
        self.initial = initial
        self.offset = off = StartOffset.between(initial, start)
        relative = rule.frame == "relative"
        self._shift: Vec3 = (off.north, off.east, off.down) if relative else (0.0, 0.0, 0.0)
        self._turn = off.yaw if relative and rule.yaw == "relative" else 0.0  # rad
        # compass headings from a relative start: blend away the heading offset
        self._blend_yaw = off.yaw if relative and rule.yaw == "absolute" else 0.0  # rad
        self._blend_s = max(trajectory.segments[0].duration, MIN_YAW_BLEND_S)

    @property
    def duration(self) -> float:
        """Mission duration [s] (placing it moves no time)."""
        return self.trajectory.duration

    def update(self, t: float) -> Reference:
        """The reference at mission time ``t`` [s], in local NED."""
        ref = self.trajectory.update(t)
        p0, turn = self.initial.position, self._turn
        rel = (ref.position[0] - p0[0], ref.position[1] - p0[1], ref.position[2] - p0[2])
        rel = rotate_yaw(rel, turn)
        sh = self._shift
        position = (p0[0] + sh[0] + rel[0], p0[1] + sh[1] + rel[1], p0[2] + sh[2] + rel[2])
        yaw_add, rate_add, acc_add = turn, 0.0, 0.0
        if self._blend_yaw:
            T = self._blend_s
            s, ds, dds = minimum_jerk((t - self.trajectory.t0) / T)
            yaw_add = self._blend_yaw * (1.0 - s)
            rate_add, acc_add = -self._blend_yaw * ds / T, -self._blend_yaw * dds / (T * T)
        r, p, y = ref.attitude
        dr, dp, dy = ref.attitude_rate
        ar, ap, ay = ref.attitude_acc
        return Reference(position, rotate_yaw(ref.velocity, turn),
                         rotate_yaw(ref.acceleration, turn), (r, p, wrap_angle(y + yaw_add)),
                         (dr, dp, dy + rate_add), (ar, ap, ay + acc_add), segment=ref.segment,
                         near_ground=ref.near_ground)


__all__ = ["StartOffset", "StartRule", "StartedTrajectory", "start_refusal", "start_rule"]
