"""autopilot.mission.start: missions flown from the measured start, or pinned and refused.

The case flown: the vehicle stands 2.5 m north and 40 deg of yaw away from the mission's
``initial``.
"""

from __future__ import annotations

import math
from typing import Any

import pytest
import yaml
from processes import ROOT

from autopilot.config import ConfigError
from autopilot.mission.references import Pose
from autopilot.mission.schema import Mission, mission_from_dict
from autopilot.types import Reference

pytestmark = pytest.mark.unit

DEG = math.pi / 180.0
START = Pose((2.5, 0.0, 0.0), (0.0, 0.0, 40 * DEG))  # on the ground, 2.5 m N, 40 deg yaw


def mission(start: dict[str, Any] | None = None, initial_yaw_deg: float = 0.0) -> Mission:
    data = yaml.safe_load((ROOT / "mission_files" / "pitch_hover_30.yaml").read_text())
    data["initial"]["attitude_deg"] = [0.0, 0.0, initial_yaw_deg]
    data["segments"] = [
        {"takeoff": {"altitude_m": 1.0, "duration_s": 2.0}},
        {"hold": {"position_m": [1.0, 0.0, -1.0], "attitude_deg": [0.0, 10.0, 0.0],
                  "transition_s": 1.5, "duration_s": 1.5}},
        {"land": {"duration_s": 3.0, "level_s": 1.0}},
    ]
    if start is not None:
        data["start"] = start
    return mission_from_dict(data, "test.yaml")


def yaw_deg(ref: Reference) -> float:
    return math.degrees(ref.attitude[2])


def test_by_default_positions_are_offsets_from_the_start_and_headings_are_compass() -> None:
    m = mission()
    placed = m.flown_from(START)
    at0 = placed.update(0.0)
    assert at0.position == pytest.approx(START.position)  # takes off where it stands
    assert yaw_deg(at0) == pytest.approx(40.0)  # ... facing where it faces
    assert at0.velocity == pytest.approx((0.0, 0.0, 0.0))
    top = placed.update(2.0)  # the take-off's end: the mission's compass heading reached
    assert top.position == pytest.approx((2.5, 0.0, -1.0)) and yaw_deg(top) == pytest.approx(0.0)
    hold = placed.update(4.0)
    assert hold.position == pytest.approx((3.5, 0.0, -1.0))  # 1 m north of the start
    assert hold.attitude == pytest.approx((0.0, 10 * DEG, 0.0))
    end = placed.update(m.duration)
    assert end.position[2] == pytest.approx(START.position[2] + 0.1)  # lands at the start
    assert end.near_ground and not placed.update(3.0).near_ground


def test_the_heading_blend_is_smooth_and_its_rates_are_its_derivatives() -> None:
    placed = mission().flown_from(START)
    h = 1e-5
    for t in (0.3, 1.0, 1.7):
        ref = placed.update(t)
        d_yaw = (placed.update(t + h).attitude[2] - placed.update(t - h).attitude[2]) / (2 * h)
        d_rate = (placed.update(t + h).attitude_rate[2] -
                  placed.update(t - h).attitude_rate[2]) / (2 * h)
        assert ref.attitude_rate[2] == pytest.approx(d_yaw, rel=1e-4, abs=1e-6)
        assert ref.attitude_acc[2] == pytest.approx(d_rate, rel=1e-4, abs=1e-5)
    # rate 0 where the blend starts and ends: no step in the yaw reference's derivative
    assert placed.update(0.0).attitude_rate[2] == pytest.approx(0.0)
    assert placed.update(2.0).attitude_rate[2] == pytest.approx(0.0)


def test_relative_yaw_turns_the_whole_mission_about_the_start() -> None:
    placed = mission({"yaw": "relative"}).flown_from(START)
    assert yaw_deg(placed.update(0.0)) == pytest.approx(40.0)
    assert yaw_deg(placed.update(2.0)) == pytest.approx(40.0)
    hold = placed.update(4.0)  # 1 m along the start's heading
    assert hold.position == pytest.approx((2.5 + math.cos(40 * DEG), math.sin(40 * DEG), -1.0))
    assert yaw_deg(hold) == pytest.approx(40.0)
    mid = placed.update(3.0)  # in the transition: the velocity turns with the mission
    assert math.atan2(mid.velocity[1], mid.velocity[0]) == pytest.approx(40 * DEG)


def test_the_start_height_is_the_ground_of_a_relative_mission() -> None:
    placed = mission().flown_from(Pose((0.0, 0.0, -0.4), (0.0, 0.0, 0.0)))  # EKF origin below
    assert placed.update(4.0).position == pytest.approx((1.0, 0.0, -1.4))
    assert placed.update(0.0).near_ground


def test_an_absolute_mission_is_flown_as_written_and_refused_beyond_its_tolerance() -> None:
    m = mission({"frame": "absolute"})
    assert m.flown_from(START).update(4.0) == m.trajectory.update(4.0)
    refusal = m.start_refusal(START)
    assert refusal is not None and refusal.startswith(
        "start is 2.50 m N, 0.00 m E, 0.00 m D and 40 deg yaw from the mission's initial pose")
    assert "tolerance 0.5 m / 10 deg" in refusal and "frame: relative" in refusal
    near = Pose((0.3, -0.3, 0.0), (0.0, 0.0, 9 * DEG))
    assert m.start_refusal(near) is None
    assert m.start_refusal(Pose((0.0, 0.0, 0.0), (0.0, 0.0, 11 * DEG))) is not None
    wide = mission({"frame": "absolute", "tolerance_m": 3.0, "tolerance_deg": 45})
    assert wide.start_refusal(START) is None
    assert mission().start_refusal(START) is None  # relative: never refused


def test_the_yaw_offset_goes_the_short_way_round() -> None:
    m = mission({"frame": "absolute"}, initial_yaw_deg=170.0)
    refusal = m.start_refusal(Pose((0.0, 0.0, 0.0), (0.0, 0.0, -170 * DEG)))
    assert refusal is not None and "and 20 deg yaw" in refusal
    placed = mission(initial_yaw_deg=170.0).flown_from(Pose((0, 0, 0), (0, 0, -170 * DEG)))
    # half way through the blend: 170 + 20 / 2 = 180 deg, not 170 - 340 / 2
    assert math.cos(placed.update(1.0).attitude[2]) == pytest.approx(-1.0)


@pytest.mark.parametrize("start, field", [({"frame": "gps"}, "start.frame"),
                                          ({"yaw": "north"}, "start.yaw"),
                                          ({"tolerance_m": -1}, "start.tolerance_m"),
                                          ({"pinned": True}, "start.pinned")])
def test_a_bad_start_block_is_refused_naming_the_field(start, field) -> None:
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        mission(start)
