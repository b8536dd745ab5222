"""No input makes it unsafe or silent: the bad inputs that need a flight controller, with
``dualduct`` and the SITL as separate processes over UDP.

A SITL that cannot start, a refused arm, the loss-of-control abort (a disturbance beyond the
pitch authority, and the pitch-90 hold with the singularity margin switched off in the
autopilot process), replays of a log moved out of its run folder or against another mission,
a tlog with flipped bytes, and a lockstep sample of the generated missions of
``tests/autopilot/test_inputs.py``.
"""

from __future__ import annotations

import json
import random
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings
from missions import MISSIONS
from processes import ENV, ROOT, dualduct, read_tlog

from autopilot.config import ConfigError
from autopilot.logs import read_log
from autopilot.mission.schema import load_mission, mission_from_dict

pytestmark = pytest.mark.process

# a level hover whose pitch disturbance grows past the pitch authority (about 1.1 N m)
TUMBLE = {
    "name": "tumble", "seed": 1,
    "segments": [{"takeoff": {"altitude_m": 2.0, "duration_s": 3.0}},
                 {"hold": {"duration_s": 10.0}}, {"land": {"duration_s": 3.0}}],
    "sim": {"disturbance": {"torque_n_m": [0, 5, 0], "force_n": [0, 0, 0],
                            "frequency_rad_s": 0.2}},
}


def _write(tmp: Path, data: dict, name: str = "m.yaml") -> Path:
    path = tmp / name
    path.write_text(yaml.safe_dump(data))
    return path


def _sim_json(mission: Path, run: Path, *extra: str) -> tuple[int, dict]:
    r = dualduct("sim", str(mission), "--log", str(run), "--json", "--no-report", *extra,
                 timeout=120)
    assert "Traceback" not in r.stderr, r.stderr[-2000:]
    return r.returncode, json.loads(r.stdout)


# -- SITL start-up errors --------------------------------------------------------------------

def test_a_bad_gcs_endpoint_reaches_sim_with_the_sitls_message(tmp_path):
    r = dualduct("sim", str(ROOT / "mission_files" / "pitch_hover_30.yaml"), "--gcs",
                 "garbage", "--log", str(tmp_path / "run"), timeout=60)
    assert r.returncode == 2
    assert "sitl exited during start-up (code 2): dualduct sitl: error: garbage" in r.stderr
    assert "no flight controller" not in r.stderr


def test_a_busy_gcs_port_reaches_sim_with_the_sitls_message(tmp_path):
    busy = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    busy.bind(("127.0.0.1", 0))
    try:
        r = dualduct("sim", str(ROOT / "mission_files" / "pitch_hover_30.yaml"), "--gcs",
                     f"udpin:127.0.0.1:{busy.getsockname()[1]}", "--log", str(tmp_path / "run"),
                     timeout=60)
    finally:
        busy.close()
    assert r.returncode == 2 and "Address already in use" in r.stderr
    assert "sitl exited during start-up" in r.stderr


# -- a refused arm ---------------------------------------------------------------------------

def test_a_refused_arm_prints_and_keeps_the_flight_controllers_reason(tmp_path):
    mission = _write(tmp_path, {"name": "tilted", "initial": {"attitude_deg": [25, 0, 0]},
                                "segments": [{"takeoff": {"altitude_m": 1, "duration_s": 2}}]})
    r = dualduct("sim", str(mission), "--log", str(tmp_path / "run"), "--no-report",
                 timeout=60)
    assert r.returncode == 2  # the flight controller refused: its setup, not the mission
    # sim flies px4-1.13 for actuator-target: PX4's result and wording
    assert "arming refused: TEMPORARILY_REJECTED (FC: Arming denied! vehicle not level (25 " \
           "deg))" in r.stdout
    assert "FC STATUSTEXT" in r.stdout
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert any("Arming denied! vehicle not level" in s for s in summary["statustext"])
    assert any("Mode OFFBOARD" in s for s in summary["statustext"])  # every one, not the last


# -- the loss-of-control abort ---------------------------------------------------------------

@pytest.mark.parametrize("action", ["disarm", "hold-trim"])
def test_a_disturbance_beyond_recovery_ends_in_the_declared_abort(action, tmp_path):
    data = dict(TUMBLE, abort={"action": action})
    code, summary = _sim_json(_write(tmp_path, data), tmp_path / "run")
    assert code == 3 and not summary["passed"] and not summary["completed"]
    abort = summary["abort"]
    assert abort["action"] == action and abort["reason"].startswith("loss of control")
    since = float(abort["reason"].split("since t = ")[1].split(" s")[0])
    assert abort["t_s"] - since == pytest.approx(0.5, abs=0.01)  # the default hold time
    assert abort["mission_time_s"] < 13.0  # long before the hold's end
    events = " ".join(summary["events"])
    assert f"abort: {'forced disarm' if action == 'disarm' else action}" in events
    assert "disarmed" in summary["events"][-1]
    sent = [m.text for m in read_tlog(tmp_path / "run" / "sitl.tlog")
            if m.get_type() == "STATUSTEXT" and m.get_srcComponent() != 1]
    assert f"Companion: loss of control, abort {action}" in sent
    # the in-process engine (campaigns) makes the same decision at the same state
    from harness.inprocess import fly_in_process
    from sitl.plant import Plant
    from sitl.scenario import SimConfig

    path = tmp_path / "m.yaml"
    mission = load_mission(path)
    inproc = fly_in_process(mission, Plant(mission.airframe, SimConfig.from_mission(path)))
    assert [e for e in inproc.events if "loss of control" in e] == \
        [e for e in summary["events"] if "loss of control" in e]


def test_the_pitch_90_hold_is_refused_and_aborts_when_the_margin_is_off(tmp_path):
    data = yaml.safe_load((ROOT / "mission_files" / "pitch_hover_30.yaml").read_text())
    data["name"] = "pitch_90"
    data["segments"][1]["hold"]["attitude_deg"] = [0.0, 90.0, 0.0]
    mission = _write(tmp_path, data)
    refused = dualduct("sim", str(mission), "--log", str(tmp_path / "refused"))
    assert refused.returncode == 2
    assert "segments[1].hold.attitude_deg: pitch 90 deg is within 10 deg of the Euler " \
           "singularity" in refused.stderr
    # the same flight with the margin switched off inside the autopilot process
    code = ("import sys\nimport autopilot.mission.schema as schema\n"
            "schema.SINGULARITY_MARGIN_DEG = 0.0\nfrom autopilot.cli import main\n"
            f"sys.exit(main(['sim', {str(mission)!r}, '--log', {str(tmp_path / 'run')!r}, "
            "'--json', '--no-report']))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV,
                       cwd=ROOT, timeout=120)
    assert r.returncode == 3, r.stderr[-2000:]
    abort = json.loads(r.stdout)["abort"]
    reached = data["segments"][0]["takeoff"]["duration_s"] + \
        data["segments"][1]["hold"]["transition_s"]  # the reference is at 90 deg from here
    # the law fights the singular attitude for a moment, then the error passes the abort's bounds
    # (30 deg, held 0.45 s): seconds after the reference gets there, long before the hold ends
    assert abort["reason"].startswith("loss of control")
    assert reached < abort["mission_time_s"] < reached + 3.0


# -- replay ----------------------------------------------------------------------------------

def test_a_replay_says_which_reference_it_used_and_why(flown_run, tmp_path):
    moved = tmp_path / "moved.tlog"
    shutil.copyfile(flown_run / "autopilot.tlog", moved)
    r = dualduct("replay", str(moved), timeout=120)
    assert r.returncode == 0
    assert "reference: log (hold-first-pose): the log's own targets: no mission given and no " \
           "summary.json beside the log names one (--mission FILE uses one)" in r.stdout
    r = dualduct("replay", str(flown_run / "autopilot.tlog"), timeout=120)
    assert f"the mission named by {flown_run / 'summary.json'}" in r.stdout


def test_a_replay_against_another_mission_is_refused_unless_forced(flown_run, tmp_path):
    other = ROOT / "mission_files" / "pitch_hover_30.yaml"
    log = str(flown_run / "autopilot.tlog")
    r = dualduct("replay", log, "--mission", str(other), timeout=120)
    assert r.returncode == 2
    assert "not the mission this log flew (--force replays against it anyway)" in r.stderr
    r = dualduct("replay", log, "--mission", str(other), "--force", "--json", timeout=120)
    assert r.returncode == 0
    assert any(n.startswith("forced: ") for n in json.loads(r.stdout)["notes"])
    r = dualduct("replay", log, "--mission", str(flown_run / "mission.yaml"), timeout=120)
    assert r.returncode == 0  # the mission it flew


# -- logs ------------------------------------------------------------------------------------

def test_flipped_bytes_leave_no_impossible_latency(flown_run, tmp_path):
    data = bytearray((flown_run / "autopilot.tlog").read_bytes())
    rng = random.Random(14)
    for _ in range(2000):
        data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
    flipped = tmp_path / "flipped.tlog"
    flipped.write_bytes(data)
    r = dualduct("report", str(flipped), "--mission", str(flown_run / "mission.yaml"),
                 "--json", timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    report = json.loads(r.stdout)
    assert report["log"]["damage"]["impossible_timestamps"] > 0
    assert report["timing"]["impossible_timestamps"] > 0
    assert report["timing"]["command_latency_max_us"] < 100_000  # not 3.9e10 us


# -- generated missions, flown ---------------------------------------------------------------

@settings(max_examples=3, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow,
                                 HealthCheck.function_scoped_fixture])
@given(MISSIONS)
def test_a_sample_of_generated_missions_flies_without_a_nan_command(tmp_path, data):
    try:
        mission = mission_from_dict(data, "generated.yaml")
    except ConfigError:
        assume(False)
        return
    assume(mission.duration <= 25.0)
    folder = tmp_path / f"run-{abs(hash(json.dumps(data, default=str)))}"
    code, summary = _sim_json(_write(tmp_path, data, "generated.yaml"), folder)
    assert code in (0, 1, 3), summary
    assert not any("invalid command" in e for e in summary["events"])
    commands = read_log(folder / "autopilot.tlog").commands
    assert commands is not None and np.isfinite(commands.wire).all()
