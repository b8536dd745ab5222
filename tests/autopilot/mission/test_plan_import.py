"""QGroundControl .plan and Mission Planner .waypoints import."""

import json
import math
import os
import subprocess
import sys

import pytest
from processes import ROOT

from autopilot.config import ConfigError
from autopilot.mission.schema import load_mission


def test_plan_waypoints_become_local_ned_relative_to_home():
    m = load_mission(ROOT / "mission_files" / "square.plan")
    ends = [s.end for s in m.trajectory.segments]
    assert ends[0].position == pytest.approx((0.0, 0.0, -2.0))  # take-off to 2 m
    assert ends[1].position == pytest.approx((2.0, 0.0, -2.0), abs=1e-6)  # 2 m north
    assert ends[2].position == pytest.approx((2.0, 2.0, -2.5), abs=1e-6)  # then 2 m east, up
    assert ends[2].attitude[2] == pytest.approx(math.pi / 2)  # NAV_WAYPOINT param 4: yaw 90
    assert ends[-1].position[2] > 0.0  # lands (aims just below ground)
    assert m.segment_kinds[0] == "takeoff" and m.segment_kinds[-1] == "land"


def test_wpl_110_file():
    m = load_mission(ROOT / "mission_files" / "triangle.waypoints")
    ends = [s.end for s in m.trajectory.segments]
    assert ends[1].position == pytest.approx((2.0, 0.0, -2.0), abs=1e-3)
    assert ends[2].position == pytest.approx((2.0, 2.0, -2.0), abs=1e-3)


def test_unsupported_and_broken_files_name_the_problem(tmp_path):
    plan = json.loads((ROOT / "mission_files" / "square.plan").read_text())
    plan["mission"]["items"][2] = {"type": "ComplexItem", "complexItemType": "survey"}
    bad = tmp_path / "survey.plan"
    bad.write_text(json.dumps(plan))
    with pytest.raises(ConfigError, match=r"mission.items\[2\]: survey is not supported"):
        load_mission(bad)
    wpl = tmp_path / "bad.waypoints"
    wpl.write_text("QGC WPL 110\n0\t1\t0\t16\n")
    with pytest.raises(ConfigError, match="line 2"):
        load_mission(wpl)
    (tmp_path / "x.plan").write_text("{not json")
    with pytest.raises(ConfigError, match="not a QGroundControl plan"):
        load_mission(tmp_path / "x.plan")


@pytest.mark.process
@pytest.mark.parametrize("name", ["square.plan", "triangle.waypoints"])
def test_imported_plan_flies_in_sitl(tmp_path, name):
    r = subprocess.run([sys.executable, "-m", "autopilot", "sim",
                        str(ROOT / "mission_files" / name), "--log", str(tmp_path),
                        "--json", "--no-report"], capture_output=True, text=True, timeout=300,
                       cwd=ROOT, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    summary = json.loads(r.stdout)
    assert r.returncode == 0, summary.get("failures")
    assert summary["completed"] and summary["metrics"]["max_position_m"] < 0.3
