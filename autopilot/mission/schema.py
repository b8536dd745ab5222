"""Mission files: one YAML file = one experiment.

Top-level keys: ``name``, ``description``, ``airframe``, ``seed``, ``initial`` (the
mission's start pose: where the SITL puts the vehicle, and the pose that falls on the measured
start, see ``start`` below; its keys and bounds: :mod:`autopilot.mission.initial`),
``start``, ``controller`` (law, rate and gains, see
:func:`autopilot.control.laws.controller_config`), ``segments`` (the reference), ``acceptance``
(what a run must reach) and ``sim`` (disturbances, wind, noise, faults: read only by the SITL).
Angles in degrees, NED/FRD. Segment kinds:

* ``takeoff: {altitude_m, duration_s}``: vertical minimum-jerk climb above the start point;
* ``hold: {position_m, attitude_deg, transition_s, duration_s}``: minimum-jerk transition to a
  pose, then hold it (omitted fields keep the previous pose);
* ``waypoints: {points: [{position_m, attitude_deg}, ...], transition_s, dwell_s}``;
* ``helix: {radius_m, rate_rad_s, climb_m_s, attitude_deg, duration_s, ramp_s, direction,
  transition_s}``: starts where the vehicle is, after an attitude transition if needed;
* ``land: {duration_s, level_s}``: level out (over ``level_s``), descend to the start height
  (a mission whose last segment is not a landing gets one of ``IMPLICIT_LAND_S``);
  the autopilot then disarms.

``abort:`` sets the loss-of-control abort (:func:`autopilot.flight.abort.abort_config`).

``start: {frame, yaw, tolerance_m, tolerance_deg}`` says where the mission is flown
(:mod:`autopilot.mission.start`): by default (``frame: relative``, ``yaw: absolute``) every
position is an offset from where the vehicle stands when it arms (``initial`` falls on the
measured start: north, east, and down from the ground under it) and headings are compass
headings, reached from the measured one over the first segment; ``yaw: relative`` also turns
the mission with the start's heading; ``frame: absolute`` flies the coordinates as written and
refuses to arm (exit 2, naming the offset) beyond ``tolerance_m`` / ``tolerance_deg`` (default
0.5 m / 10 deg) from ``initial``.

Limits, each refused naming the field (the reason in brackets):

* pitch within :data:`SINGULARITY_MARGIN_DEG` of +-90 deg, at the start pose, at every pose
  and along every transition [the control model's ZYX Euler angles are singular at pitch
  +-90 deg: R_f and the rate map (3.18) lose rank and the law commands unbounded torque];
* an attitude the airframe cannot hover at (thrust limit, tilt ranges), at every pose and at
  :data:`TRANSITION_CHECKS` points inside every attitude transition [a transition between two
  feasible attitudes can pass through an infeasible one];
* ``L1 * dt`` or ``L2 * dt`` above :data:`MAX_GAIN_STEP`, dt = 1 / ``rate_hz`` [the error
  dynamics of (4.18), e' = -L1 e + Q and Q' = -L2 Q, have poles -L1 and -L2; the loop closes
  them once per period with a period of delay, which is stable only for L dt < 2 and rings
  above 1];
* a segment longer than :data:`MAX_SEGMENT_S`, or a mission longer than
  :data:`MAX_MISSION_S` [a flight is minutes; the autopilot log grows ~1 MB per 10 s]; a
  duration, transition or dwell between 0 and :data:`MIN_SEGMENT_S` [shorter than a few
  control periods, and a minimum-jerk profile divides by its square];
* more than :data:`MAX_POSES` segments and waypoints together [each is a Python object built
  and searched every control step];
* a file over :data:`autopilot.config.MAX_FILE_BYTES` bytes, or a key given twice in one
  mapping (:func:`autopilot.config.load_yaml`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from autopilot.config import MAX_FILE_BYTES, ConfigError, Section, load_yaml
from autopilot.control.laws import ControllerConfig, controller_config
from autopilot.control.trim import hover_trim
from autopilot.flight.abort import AbortConfig, abort_config
from autopilot.mission.initial import parse_initial
from autopilot.mission.plan_import import load_plan, load_waypoints
from autopilot.mission.references import Helix, Pose, Segment, Trajectory, Transition, hold
from autopilot.mission.start import StartedTrajectory, StartRule, start_refusal, start_rule
from autopilot.vehicle.airframe import Airframe, load_airframe

SEGMENT_KINDS = ("takeoff", "hold", "waypoints", "helix", "land")
LAND_OVERSHOOT_M = 0.1  # m below the start height that a landing aims for
IMPLICIT_LAND_S = 5.0  # s, descent of the landing added to a mission that does not end in one
_DEG = math.pi / 180.0
SINGULARITY_MARGIN_DEG = 10.0  # deg: |pitch| <= 90 - this everywhere on the reference
TRANSITION_CHECKS = 7  # interior points of an attitude transition checked for hover trim
MAX_GAIN_STEP = 1.0  # largest L1 * dt and L2 * dt (the loop's discrete stability margin)
MAX_SEGMENT_S = 3600.0  # s, longest segment, transition or dwell
MIN_SEGMENT_S = 0.01  # s, shortest one that is not 0: a few control periods
MAX_MISSION_S = 7200.0  # s, longest mission
MAX_POSES = 1000  # segments plus waypoints in one mission


@dataclass(frozen=True)
class Acceptance:
    """What a flown mission must reach, measured over the scored windows."""

    rms_position_m: float = math.inf  # RMS of the position error norm [m]
    rms_attitude_deg: float = math.inf  # RMS of the attitude error norm [deg]
    max_position_m: float = math.inf  # largest position error norm [m]
    # commanded tilt rates, worst tilt, as a share of its servo slew rate
    tilt_rate_p99_share: float = 1.0  # 99th percentile
    tilt_rate_rms_share: float = 0.25  # RMS
    scored: tuple[str, ...] = ("hold", "waypoints", "helix")  # segment kinds scored
    skip_transition: bool = True  # score a segment only after its transition


@dataclass(frozen=True)
class Mission:
    """A validated mission."""

    name: str
    description: str
    source: str
    airframe: Airframe
    seed: int
    initial: Pose
    controller: ControllerConfig
    trajectory: Trajectory
    segment_kinds: tuple[str, ...]  # kind of each trajectory segment (for the progress phase)
    score_windows: tuple[tuple[float, float], ...]  # mission-time windows scored [s]
    acceptance: Acceptance
    raw: dict = field(repr=False)  # the file's mapping (the SITL reads `sim` and `initial`)
    abort: AbortConfig = AbortConfig()  # the loss-of-control abort
    start: StartRule = StartRule()  # where it is flown: relative to the start, or pinned

    @property
    def duration(self) -> float:
        return self.trajectory.duration

    def flown_from(self, start: Pose) -> StartedTrajectory:
        """The reference flown from the pose measured at arming (local NED)."""
        return StartedTrajectory(self.trajectory, self.initial, start, self.start)

    def start_refusal(self, start: Pose) -> str | None:
        """Why the vehicle may not arm at ``start``, or None."""
        return start_refusal(self.start, self.initial, start)


def _pose(sec: Section, previous: Pose) -> Pose:
    pos = sec.vector3("position_m", list(previous.position), minimum=-1e4, maximum=1e4)
    att = sec.vector3("attitude_deg", [math.degrees(a) for a in previous.attitude],
                      minimum=-180.0, maximum=180.0, scale=_DEG)
    return Pose(pos, att)


def _seconds(sec: Section, key: str, *default: float, zero: bool = False) -> float:
    """A duration: 0 (where ``zero``) or within ``MIN_SEGMENT_S .. MAX_SEGMENT_S``."""
    value = sec.number(key, *default, minimum=0.0, maximum=MAX_SEGMENT_S)
    if value < MIN_SEGMENT_S and (value != 0.0 or not zero):
        raise sec.error(key, f"must be {'0 or ' if zero else ''}at least {MIN_SEGMENT_S:g} s, "
                             f"got {value!r}")
    return value


def _check_attitude(sec: Section, key: str, pose: Pose, airframe: Airframe,
                    start: Pose | None = None) -> None:
    """Reject an attitude near the Euler singularity or that the airframe cannot hover at
    (tilt range, thrust): ``pose``, and with ``start`` the attitudes on the way there (the
    start itself was checked as the pose before)."""
    limit = 90.0 - SINGULARITY_MARGIN_DEG
    pitch = math.degrees(pose.attitude[1])
    if abs(pitch) > limit + 1e-9:  # pitch moves linearly between poses: the poses bound it
        raise sec.error(key, f"pitch {pitch:g} deg is within {SINGULARITY_MARGIN_DEG:g} deg of "
                             f"the Euler singularity at +-90 deg (|pitch| <= {limit:g})")
    attitudes = [pose.attitude]
    if start is not None and start.attitude[:2] != pose.attitude[:2]:
        (r0, p0, _), (r1, p1, yaw) = start.attitude, pose.attitude
        n = TRANSITION_CHECKS + 1
        attitudes += [(r0 + (r1 - r0) * k / n, p0 + (p1 - p0) * k / n, yaw) for k in range(1, n)]
    for att in attitudes:
        trim = hover_trim(airframe, *att)
        if not trim.feasible:
            way = "" if att is pose.attitude else " on the way there"
            raise sec.error(key, f"cannot hover at roll/pitch {math.degrees(att[0]):g}/"
                                 f"{math.degrees(att[1]):g} deg{way} on airframe "
                                 f"{airframe.name}: {trim.violations[0]}")


def _segments(top: Section, airframe: Airframe, start: Pose) -> tuple[list[Segment], list[str],
                                                                       list[float]]:
    """Trajectory segments, their kinds and the transition time at the start of each."""
    new: list[tuple[Segment, str, float]]
    items = top.sequence("segments")
    if not items:
        raise top.error("segments", "must list at least one segment")
    if len(items) > MAX_POSES:
        raise top.error("segments", f"{len(items)} segments, at most {MAX_POSES}")
    segs: list[Segment] = []
    kinds: list[str] = []
    transitions: list[float] = []
    current = start
    last = items[-1]
    if not (isinstance(last, dict) and "land" in last):
        # the autopilot lands at the mission's end (SPEC 5): a mission that does not end in a
        # landing gets one, or a vehicle held on the ground (or hovering) would never touch
        # down with thrust below its weight and the flight would never end
        items = [*items, {"land": {"duration_s": IMPLICIT_LAND_S}}]
    for i, item in enumerate(items):
        where = f"segments[{i}]"
        if not isinstance(item, dict) or len(item) != 1:
            raise ConfigError(top.source, where, "must be a mapping with one key, the segment "
                                                 f"kind ({', '.join(SEGMENT_KINDS)})")
        kind, body = next(iter(item.items()))
        if kind not in SEGMENT_KINDS:
            raise ConfigError(top.source, f"{where}.{kind}",
                              f"unknown segment kind (allowed: {', '.join(SEGMENT_KINDS)})")
        s = Section(body, top.source, f"{where}.{kind}")
        if kind == "takeoff":
            alt = s.number("altitude_m", positive=True, maximum=1000.0)
            dur = _seconds(s, "duration_s")
            goal = Pose((current.position[0], current.position[1], start.position[2] - alt),
                        (0.0, 0.0, current.attitude[2]))
            new = [(Transition(current, goal, dur), kind, dur)]
        elif kind == "hold":
            goal = _pose(s, current)
            _check_attitude(s, "attitude_deg", goal, airframe, current)
            trans = _seconds(s, "transition_s", 5.0, zero=True)
            new = [(Transition(current, goal, trans, _seconds(s, "duration_s", zero=True)), kind,
                    trans)]
        elif kind == "waypoints":
            trans = _seconds(s, "transition_s", 5.0, zero=True)
            dwell = _seconds(s, "dwell_s", 2.0, zero=True)
            points = s.sequence("points")
            if not points:
                raise s.error("points", "must list at least one waypoint")
            if len(points) + len(segs) > MAX_POSES:
                raise s.error("points", f"{len(points)} waypoints after {len(segs)} segments, "
                                        f"at most {MAX_POSES} together")
            new = []
            for j, p in enumerate(points):
                ps = Section(p, top.source, f"{where}.{kind}.points[{j}]")
                goal = _pose(ps, current)
                _check_attitude(ps, "attitude_deg", goal, airframe, current)
                ps.done()
                new.append((Transition(current, goal, trans, dwell), kind, trans))
                current = new[-1][0].end
        elif kind == "helix":
            att = s.vector3("attitude_deg", [math.degrees(a) for a in current.attitude],
                            minimum=-180.0, maximum=180.0, scale=_DEG)
            trans = _seconds(s, "transition_s", 5.0, zero=True)
            goal = Pose(current.position, att)
            _check_attitude(s, "attitude_deg", goal, airframe, current)
            radius = s.number("radius_m", positive=True, maximum=1000.0)
            direction = s.string("direction", "ccw", choices=("ccw", "cw"))
            helix = Helix((current.position[0] - radius, current.position[1], current.position[2]),
                          radius, s.number("rate_rad_s", positive=True, maximum=10.0),
                          s.number("climb_m_s", 0.0, minimum=-10.0, maximum=10.0), att,
                          _seconds(s, "duration_s"),
                          direction == "ccw",
                          _seconds(s, "ramp_s", 0.0, zero=True))
            new = [(Transition(current, goal, trans), "helix-transition", trans)] if trans else []
            new.append((helix, kind, 0.0))
        else:  # land
            dur = _seconds(s, "duration_s")
            level = Pose(current.position, (0.0, 0.0, current.attitude[2]))
            tilt = max(abs(current.attitude[0]), abs(current.attitude[1]))
            new = []
            level_time = _seconds(s, "level_s", 5.0)
            if tilt > 0.0:  # level out first: pitch is the weak channel (README, Hover trim)
                new.append((Transition(current, level, level_time), kind, level_time))
            # aim a little below the start height so the vehicle settles on the ground with
            # thrust below its weight (the flight controller's touchdown test); estimators
            # hold in ground contact (Reference.near_ground), so this error is not learnt
            goal = Pose((current.position[0], current.position[1],
                         start.position[2] + LAND_OVERSHOOT_M), level.attitude)
            new.append((Transition(level, goal, dur), kind, dur))
        s.done()
        for seg, seg_kind, skip in new:
            segs.append(seg)
            kinds.append(seg_kind)
            transitions.append(skip)
        current = new[-1][0].end
    return segs, kinds, transitions


def _acceptance(top: Section) -> Acceptance:
    s = top.section("acceptance", {})
    d = Acceptance()
    scored = s.raw("scored", list(d.scored))
    if not isinstance(scored, list) or any(k not in SEGMENT_KINDS for k in scored):
        raise s.error("scored", f"must be a list of segment kinds ({', '.join(SEGMENT_KINDS)})")
    out = Acceptance(
        rms_position_m=s.number("rms_position_m", math.inf, positive=True),
        rms_attitude_deg=s.number("rms_attitude_deg", math.inf, positive=True),
        max_position_m=s.number("max_position_m", math.inf, positive=True),
        tilt_rate_p99_share=s.number("tilt_rate_p99_share", d.tilt_rate_p99_share,
                                     positive=True),
        tilt_rate_rms_share=s.number("tilt_rate_rms_share", d.tilt_rate_rms_share,
                                     positive=True),
        scored=tuple(scored),
        skip_transition=s.boolean("skip_transition", True),
    )
    s.done()
    return out


def _checked_gains(top: Section, config: ControllerConfig) -> ControllerConfig:
    """Refuse L1 and L2 the loop cannot run at its rate (module docstring, Limits)."""
    dt = 1.0 / config.rate_hz
    for key, gains in (("L1", config.l1), ("L2", config.l2)):
        worst = max(gains)
        if worst * dt > MAX_GAIN_STEP:
            raise ConfigError(top.source, f"controller.{key}",
                              f"{worst:g} times the period {dt:g} s is {worst * dt:.3g}, above "
                              f"{MAX_GAIN_STEP:g} (at most {MAX_GAIN_STEP / dt:g} at "
                              f"{config.rate_hz:g} Hz)")
    return config


def mission_from_dict(data: Any, source: str) -> Mission:
    """Validate a mission mapping; errors name the file and field."""
    top = Section(data, source)
    name = top.string("name", Path(source).stem)
    description = top.string("description", "")
    airframe = load_airframe(top.string("airframe", "default"))
    seed = int(top.number("seed", 0, integer=True, minimum=0))
    ini = top.section("initial", {})
    state = parse_initial(ini)  # the plant starts from the same block (sitl.scenario)
    initial = Pose(state.position_m, state.attitude_rad)
    _check_attitude(ini, "attitude_deg", initial, airframe)
    controller = _checked_gains(top, controller_config(top.section("controller", {})))
    segs, kinds, transitions = _segments(top, airframe, initial)
    acceptance = _acceptance(top)
    abort = abort_config(top.section("abort", {}))
    placement = start_rule(top.section("start", {}))
    top.raw("sim", None)  # validated by the SITL's scenario parser
    top.done()
    trajectory = Trajectory(segs, ground_down_m=initial.position[2])
    if trajectory.duration > MAX_MISSION_S:
        raise top.error("segments", f"the mission lasts {trajectory.duration:g} s, at most "
                                    f"{MAX_MISSION_S:g} s")
    windows = []
    for i, kind in enumerate(kinds):
        if kind in acceptance.scored:
            start = trajectory.starts[i] + (transitions[i] if acceptance.skip_transition else 0.0)
            end = trajectory.starts[i] + segs[i].duration
            if end > start:
                windows.append((start, end))
    return Mission(name, description, source, airframe, seed, initial, controller, trajectory,
                   tuple(kinds), tuple(windows), acceptance, data, abort, placement)


def load_mission(path: str | Path) -> Mission:
    """Load and validate a mission: YAML, QGroundControl ``.plan`` or ``.waypoints`` (WPL 110).

    Raises ConfigError naming the file and field.
    """
    path = Path(path)
    if not path.exists():
        raise ConfigError(str(path), "", "no such mission file")
    if path.is_file() and path.stat().st_size > MAX_FILE_BYTES:
        raise ConfigError(str(path), "", f"file larger than {MAX_FILE_BYTES} bytes (a mission "
                                         "is a few kB)")
    if path.suffix == ".plan":
        return mission_from_dict(load_plan(path), str(path))
    if path.suffix == ".waypoints":
        return mission_from_dict(load_waypoints(path), str(path))
    return mission_from_dict(load_yaml(path), str(path))


def hover_pose(mission: Mission) -> Pose:
    """The pose at the end of the mission's trajectory."""
    return mission.trajectory.segments[-1].end


__all__ = ["Acceptance", "Mission", "hold", "load_mission", "mission_from_dict", "hover_pose"]
