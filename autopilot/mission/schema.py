"""Mission files: one YAML file = one experiment.

Top-level keys: ``name``, ``description``, ``airframe``, ``seed``, ``initial`` (start pose,
also read by the SITL), ``controller`` (law, rate and gains, see
:func:`autopilot.control.laws.controller_config`), ``segments`` (the reference), ``acceptance``
(what a run must reach) and ``sim`` (disturbances, wind, noise, faults: read only by the SITL).
Angles in degrees, NED/FRD. Segment kinds:

* ``takeoff: {altitude_m, duration_s}``: vertical minimum-jerk climb above the start point;
* ``hold: {position_m, attitude_deg, transition_s, duration_s}``: minimum-jerk transition to a
  pose, then hold it (omitted fields keep the previous pose);
* ``waypoints: {points: [{position_m, attitude_deg}, ...], transition_s, dwell_s}``;
* ``helix: {radius_m, rate_rad_s, climb_m_s, attitude_deg, duration_s, ramp_s, direction,
  transition_s}``: starts where the vehicle is, after an attitude transition if needed;
* ``land: {duration_s, level_s}``: level out (over ``level_s``), descend to the start height;
  the autopilot then disarms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from autopilot.config import ConfigError, Section, load_yaml
from autopilot.control.laws import ControllerConfig, controller_config
from autopilot.control.trim import hover_trim
from autopilot.mission.plan_import import load_plan, load_waypoints
from autopilot.mission.references import Helix, Pose, Segment, Trajectory, Transition, hold
from autopilot.vehicle.airframe import Airframe, load_airframe

SEGMENT_KINDS = ("takeoff", "hold", "waypoints", "helix", "land")
LAND_OVERSHOOT_M = 0.1  # m below the start height that a landing aims for
_DEG = math.pi / 180.0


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

    @property
    def duration(self) -> float:
        return self.trajectory.duration


def _pose(sec: Section, previous: Pose) -> Pose:
    pos = sec.vector3("position_m", list(previous.position), minimum=-1e4, maximum=1e4)
    att = sec.vector3("attitude_deg", [math.degrees(a) for a in previous.attitude],
                      minimum=-180.0, maximum=180.0, scale=_DEG)
    return Pose(pos, att)


def _check_attitude(sec: Section, key: str, pose: Pose, airframe: Airframe) -> None:
    """Reject attitudes the airframe cannot hover at (tilt range, thrust)."""
    trim = hover_trim(airframe, *pose.attitude)
    if not trim.feasible:
        raise sec.error(key, f"cannot hover at roll/pitch {math.degrees(pose.attitude[0]):g}/"
                             f"{math.degrees(pose.attitude[1]):g} deg on airframe "
                             f"{airframe.name}: {trim.violations[0]}")


def _segments(top: Section, airframe: Airframe, start: Pose) -> tuple[list[Segment], list[str],
                                                                       list[float]]:
    """Trajectory segments, their kinds and the transition time at the start of each."""
    new: list[tuple[Segment, str, float]]
    items = top.sequence("segments")
    if not items:
        raise top.error("segments", "must list at least one segment")
    segs: list[Segment] = []
    kinds: list[str] = []
    transitions: list[float] = []
    current = start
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
            dur = s.number("duration_s", positive=True)
            goal = Pose((current.position[0], current.position[1], start.position[2] - alt),
                        (0.0, 0.0, current.attitude[2]))
            new = [(Transition(current, goal, dur), kind, dur)]
        elif kind == "hold":
            goal = _pose(s, current)
            _check_attitude(s, "attitude_deg", goal, airframe)
            trans = s.number("transition_s", 5.0, minimum=0.0)
            new = [(Transition(current, goal, trans, s.number("duration_s", minimum=0.0)), kind,
                    trans)]
        elif kind == "waypoints":
            trans = s.number("transition_s", 5.0, minimum=0.0)
            dwell = s.number("dwell_s", 2.0, minimum=0.0)
            points = s.sequence("points")
            if not points:
                raise s.error("points", "must list at least one waypoint")
            new = []
            for j, p in enumerate(points):
                ps = Section(p, top.source, f"{where}.{kind}.points[{j}]")
                goal = _pose(ps, current)
                _check_attitude(ps, "attitude_deg", goal, airframe)
                ps.done()
                new.append((Transition(current, goal, trans, dwell), kind, trans))
                current = new[-1][0].end
        elif kind == "helix":
            att = s.vector3("attitude_deg", [math.degrees(a) for a in current.attitude],
                            scale=_DEG)
            trans = s.number("transition_s", 5.0, minimum=0.0)
            goal = Pose(current.position, att)
            _check_attitude(s, "attitude_deg", goal, airframe)
            radius = s.number("radius_m", positive=True, maximum=1000.0)
            direction = s.string("direction", "ccw", choices=("ccw", "cw"))
            helix = Helix((current.position[0] - radius, current.position[1], current.position[2]),
                          radius, s.number("rate_rad_s", positive=True, maximum=10.0),
                          s.number("climb_m_s", 0.0, minimum=-10.0, maximum=10.0), att,
                          s.number("duration_s", positive=True), direction == "ccw",
                          s.number("ramp_s", 0.0, minimum=0.0))
            new = [(Transition(current, goal, trans), "helix-transition", trans)] if trans else []
            new.append((helix, kind, 0.0))
        else:  # land
            dur = s.number("duration_s", positive=True)
            level = Pose(current.position, (0.0, 0.0, current.attitude[2]))
            tilt = max(abs(current.attitude[0]), abs(current.attitude[1]))
            new = []
            level_time = s.number("level_s", 5.0, positive=True)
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


def mission_from_dict(data: Any, source: str) -> Mission:
    """Validate a mission mapping; errors name the file and field."""
    top = Section(data, source)
    name = top.string("name", Path(source).stem)
    description = top.string("description", "")
    airframe = load_airframe(top.string("airframe", "default"))
    seed = int(top.number("seed", 0, integer=True, minimum=0))
    ini = top.section("initial", {})
    pos = ini.vector3("position_m", [0.0, 0.0, 0.0])
    att = ini.vector3("attitude_deg", [0.0, 0.0, 0.0], minimum=-180.0, maximum=180.0,
                      scale=_DEG)
    ini.raw("velocity_m_s", None)  # read by the SITL
    ini.raw("rates_deg_s", None)
    ini.done()
    if pos[2] > 0.0:
        raise ini.error("position_m", "down must be <= 0: the ground is at z = 0 (NED)")
    initial = Pose(pos, att)
    controller = controller_config(top.section("controller", {}))
    segs, kinds, transitions = _segments(top, airframe, initial)
    acceptance = _acceptance(top)
    top.raw("sim", None)  # validated by the SITL's scenario parser
    top.done()
    trajectory = Trajectory(segs, ground_down_m=initial.position[2])
    windows = []
    for i, kind in enumerate(kinds):
        if kind in acceptance.scored:
            start = trajectory.starts[i] + (transitions[i] if acceptance.skip_transition else 0.0)
            end = trajectory.starts[i] + segs[i].duration
            if end > start:
                windows.append((start, end))
    return Mission(name, description, source, airframe, seed, initial, controller, trajectory,
                   tuple(kinds), tuple(windows), acceptance, data)


def load_mission(path: str | Path) -> Mission:
    """Load and validate a mission: YAML, QGroundControl ``.plan`` or ``.waypoints`` (WPL 110).

    Raises ConfigError naming the file and field.
    """
    path = Path(path)
    if not path.exists():
        raise ConfigError(str(path), "", "no such mission file")
    if path.suffix == ".plan":
        return mission_from_dict(load_plan(path), str(path))
    if path.suffix == ".waypoints":
        return mission_from_dict(load_waypoints(path), str(path))
    return mission_from_dict(load_yaml(path), str(path))


def hover_pose(mission: Mission) -> Pose:
    """The pose at the end of the mission's trajectory."""
    return mission.trajectory.segments[-1].end


__all__ = ["Acceptance", "Mission", "hold", "load_mission", "mission_from_dict", "hover_pose"]
