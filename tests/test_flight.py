"""End to end: the autopilot and the SITL as separate processes over UDP on 127.0.0.1.

Every mission file is flown by ``dualduct sim`` (SITL child process, lockstep) to its own
acceptance criteria with the realistic plant; each output profile flies the 30 degree hover;
killing the autopilot mid-flight leaves the SITL's offboard-loss failsafe to disarm.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from processes import ENV, ROOT, dualduct, stop

from autopilot.analysis.report import PLOTS
from autopilot.mission.schema import load_mission
from autopilot.wire.addresses import free_udp_port
from autopilot.wire.endpoint import MavLink, mavlink

pytestmark = pytest.mark.process  # real sockets and separate processes

M = mavlink
MISSIONS = sorted((ROOT / "mission_files").glob("*.yaml"))
WAIT = 60.0  # s, bound of every wall-clock wait


@pytest.mark.parametrize("mission", MISSIONS, ids=[p.stem for p in MISSIONS])
def test_every_mission_flies_to_its_acceptance(mission, tmp_path):
    r = dualduct("sim", str(mission), "--log", str(tmp_path), "--json", "--no-report")
    summary = json.loads(r.stdout)
    assert r.returncode == 0, (summary.get("failures"), summary.get("events"))
    assert summary["passed"] and summary["completed"]
    acc = load_mission(mission).acceptance
    m = summary["metrics"]
    assert m["rms_position_m"] <= acc.rms_position_m
    assert m["rms_attitude_deg"] <= acc.rms_attitude_deg
    assert "touchdown: disarming" in " ".join(summary["events"])
    assert (tmp_path / "autopilot.tlog").stat().st_size > 0
    assert (tmp_path / "sitl.tlog").stat().st_size > 0


@pytest.mark.parametrize("profile", ["px4-actuator-set", "ardupilot-rc-override"])
def test_each_output_profile_flies_the_30_degree_hover(profile, tmp_path):
    mission = ROOT / "mission_files" / "pitch_hover_30.yaml"
    setup = ["--defaults", str(ROOT / "firmware_params" / "ardupilot-rc-override.parm")] \
        if profile == "ardupilot-rc-override" else []  # ArduCopter refuses to arm without it
    r = dualduct("sim", str(mission), "--output", profile, "--log", str(tmp_path), "--json",
                 *setup)
    summary = json.loads(r.stdout)
    assert r.returncode == 0, summary.get("failures")
    assert summary["output"] == profile and summary["passed"]
    # the run folder has the report, its plots and the mission as flown; the report's shadow
    # replay of this very log reproduces every command sent in this profile
    report = summary["report"]
    assert report["shadow"]["match"] and report["shadow"]["compared"] > 10000
    full = json.loads((tmp_path / "report.json").read_text())
    # ArduCopter has no ACTUATOR_OUTPUT_STATUS (the request is refused): no servo feedback,
    # so no commanded-against-achieved plot; PX4's SITL gives it
    feedback = "note" not in full["actuators"]["tilt_tracking"]
    assert feedback == profile.startswith("px4")
    assert sorted(report["plots"]) == sorted(f"{p}.png" for p in PLOTS
                                             if feedback or p != "tilt_tracking")
    assert (tmp_path / "mission.yaml").read_text() == mission.read_text()
    # the SITL obeyed this profile's messages: its summary line counts no rejects
    assert "rejected 0" in summary["sitl"]


def write_mission(tmp_path: Path, change) -> Path:
    data = yaml.safe_load((ROOT / "mission_files" / "pitch_hover_30.yaml").read_text())
    change(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("change, field", [
    (lambda d: d.update(wind_speed=3), "wind_speed"),
    (lambda d: d["controller"].update(rate_hz="fast"), "controller.rate_hz"),
    (lambda d: d.pop("segments"), "segments"),
    (lambda d: d["segments"][1]["hold"].update(attitude_deg=[0, 120, 0]),
     "segments[1].hold.attitude_deg"),
    (lambda d: d["sim"]["sensors"].update(latency_s=-1), "sim.sensors.latency_s"),
])
def test_bad_mission_exits_2_naming_the_field(tmp_path, change, field):
    path = write_mission(tmp_path, change)
    r = dualduct("sim", str(path), "--log", str(tmp_path / "run"))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr
    assert f"bad.yaml: {field}" in lines[0]


def test_broken_yaml_exits_2(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("name: x\nsegments: [\n")
    r = dualduct("sim", str(path))
    assert r.returncode == 2 and "invalid YAML" in r.stderr


def _wait_for(link: MavLink, cond, what: str):
    deadline = time.monotonic() + WAIT
    while time.monotonic() < deadline:
        for m in link.recv(0.2):
            if cond(m):
                return m
    raise AssertionError(f"timed out waiting for {what}")


def test_killing_the_autopilot_triggers_the_sitl_failsafe(tmp_path):
    mission = ROOT / "mission_files" / "pitch_hover_30.yaml"
    port, gcs_port = free_udp_port(), free_udp_port()
    gcs = MavLink(f"udpin:127.0.0.1:{gcs_port}", 255, 190)
    sitl = subprocess.Popen([sys.executable, "-m", "sitl", "--mission", str(mission),
                             "--companion", f"udpout:127.0.0.1:{port}",
                             "--gcs", f"udpout:127.0.0.1:{gcs_port}", "--lockstep",
                             "--exit-with-parent"], env=ENV, cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    pilot = subprocess.Popen([sys.executable, "-m", "autopilot", "fly", str(mission),
                              "--connect", f"udpin:127.0.0.1:{port}", "--log",
                              str(tmp_path / "run"), "--json"], env=ENV, cwd=tmp_path,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(gcs, lambda m: m.get_type() == "LOCAL_POSITION_NED" and m.z < -1.5,
                  "the vehicle airborne")
        killed_at = time.time()
        pilot.send_signal(signal.SIGKILL)
        pilot.wait(timeout=10)
        killed_ms = _wait_for(gcs, lambda m: m.get_type() == "ATTITUDE", "state").time_boot_ms
        text = _wait_for(gcs, lambda m: m.get_type() == "STATUSTEXT" and
                         "failsafe" in m.text.lower(), "the failsafe STATUSTEXT")
        disarmed = _wait_for(gcs, lambda m: m.get_type() == "HEARTBEAT" and not (
            m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED), "a disarmed HEARTBEAT")
        assert "offboard" in text.text.lower()
        assert disarmed.system_status in (M.MAV_STATE_CRITICAL, M.MAV_STATE_STANDBY)
        after = _wait_for(gcs, lambda m: m.get_type() == "ATTITUDE", "state").time_boot_ms
        assert after > killed_ms  # the SITL kept running on its own clock
        # the killed autopilot's log is readable up to at most 0.5 s before the kill
        from pymavlink import mavutil
        log = mavutil.mavlink_connection(str(tmp_path / "run" / "autopilot.tlog"))
        n, last = 0, 0.0
        while (m := log.recv_match()) is not None:
            n += m.get_type() == "SET_ACTUATOR_CONTROL_TARGET"
            last = m._timestamp
        assert killed_at - last <= 0.5
        assert n > 100
    finally:
        stop(pilot, sitl)
        gcs.close()


def test_a_re_sent_state_read_with_its_new_one_draws_no_second_answer():
    """A lockstep re-send already waiting beside the state it repeats (the autopilot was slow
    to read) is answered once, with the state; a re-send read alone is answered again (the
    answer was lost). A duplicate unstamped answer would tick the next state early."""
    from autopilot.flight.process import Flight

    port = free_udp_port()
    pilot = MavLink(f"udpin:127.0.0.1:{port}", 1, 191)
    fc = MavLink(f"udpout:127.0.0.1:{port}", 1, 1)
    mission = load_mission(ROOT / "mission_files" / "pitch_hover_30.yaml")
    try:
        flight = Flight(pilot, mission)

        def publish(ms: int) -> None:  # one publication: LOCAL_POSITION_NED, then ATTITUDE
            fc.queue(fc.mav.local_position_ned_encode(ms, 0, 0, 0, 0, 0, 0))
            fc.queue(fc.mav.attitude_encode(ms, 0, 0, 0, 0, 0, 0))
            fc.flush()

        def read(publications: int) -> list:
            got: list = []
            deadline = time.monotonic() + WAIT
            while len(got) < 2 * publications:
                assert time.monotonic() < deadline, "a publication did not arrive"
                got += pilot.recv(WAIT)
            return got

        def answered(*stamps_ms: int) -> bool:
            """The actuator answers the FC received are for these states, in this order."""
            pilot.flush()
            got: list = []
            deadline = time.monotonic() + WAIT
            while len(got) < len(stamps_ms) and time.monotonic() < deadline:
                got += [m.time_usec // 1000 for m in fc.recv(0.1)
                        if m.get_type() == "SET_ACTUATOR_CONTROL_TARGET"]
            return got == list(stamps_ms)

        publish(4)
        flight._handle_batch(read(1), time.monotonic())
        assert answered(4)
        publish(8)
        publish(8)  # the FC's re-send, here before the autopilot read the first copy
        flight._handle_batch(read(2), time.monotonic())
        publish(12)  # (anything answered twice above would come before this state's answer)
        flight._handle_batch(read(1), time.monotonic())
        assert answered(8, 12) and flight.resends == 0
        publish(12)  # a re-send read alone: the answer was lost
        flight._handle_batch(read(1), time.monotonic())
        assert answered(12) and flight.resends == 1
    finally:
        pilot.close()
        fc.close()
