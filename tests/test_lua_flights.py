"""The ``ardupilot-lua`` profile end to end: the autopilot, the ``ardupilot-copter`` SITL
personality and the very ``dualduct.lua`` that ``dualduct firmware ardupilot-lua`` installs,
run by the SITL's Lua host."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from processes import ENV, ROOT, dualduct, read_tlog, stop

from autopilot.fc_files.ardupilot_lua import SCRIPT, TIMEOUT_MS, boot_parameters, install
from autopilot.mission.schema import load_mission
from autopilot.vehicle.airframe import load_airframe
from autopilot.wire.addresses import free_udp_port
from autopilot.wire.endpoint import MavLink, mavlink

pytestmark = pytest.mark.process

M = mavlink
MISSIONS = sorted((ROOT / "mission_files").glob("*.yaml"))
WAIT = 60.0  # s, bound of every wall-clock wait
LOOP_MS = 2.5  # ArduCopter's 400 Hz main loop, the override timeout's granularity


@pytest.mark.parametrize("mission", MISSIONS, ids=[p.stem for p in MISSIONS])
def test_every_mission_flies_through_the_lua_driver(mission: Path, tmp_path: Path) -> None:
    r = dualduct("sim", str(mission), "--output", "ardupilot-lua", "--log", str(tmp_path),
                 "--json", "--no-report")
    summary = json.loads(r.stdout)
    assert r.returncode == 0, (summary.get("failures"), summary.get("events"))
    acc = load_mission(mission).acceptance
    m = summary["metrics"]
    assert summary["passed"] and m["rms_position_m"] <= acc.rms_position_m
    assert m["rms_attitude_deg"] <= acc.rms_attitude_deg
    assert "sitl (ardupilot-copter)" in summary["sitl"]
    # the SITL ran the packaged script, installed into the run folder byte for byte
    assert (tmp_path / "firmware" / "scripts" / SCRIPT.name).read_bytes() == SCRIPT.read_bytes()


def _wait_for(link: MavLink, cond: Any, what: str, seen: list[Any] | None = None) -> Any:
    deadline = time.monotonic() + WAIT
    while time.monotonic() < deadline:
        for m in link.recv(0.5):
            if seen is not None:
                seen.append(m)
            if cond(m):
                return m
    raise AssertionError(f"timed out waiting for {what}")


def test_killing_the_autopilot_puts_the_outputs_at_their_safe_values_within_the_timeout(
        tmp_path: Path) -> None:
    mission = ROOT / "mission_files" / "pitch_hover_30.yaml"
    airframe = load_airframe("default")
    fw = tmp_path / "fw"
    fw.mkdir()
    boot = fw / "boot.param"
    boot.write_text(boot_parameters(install(fw, airframe)))
    port, gcs_port = free_udp_port(), free_udp_port()
    gcs = MavLink(f"udpin:127.0.0.1:{gcs_port}", 255, 190)
    sitl = subprocess.Popen(
        [sys.executable, "-m", "sitl", "--firmware", "ardupilot-copter", "--mission",
         str(mission), "--defaults", str(boot), "--scripts", str(fw / "scripts"),
         "--companion", f"udpout:127.0.0.1:{port}", "--gcs", f"udpout:127.0.0.1:{gcs_port}",
         "--lockstep", "--lockstep-timeout", "0.5", "--exit-with-parent"],
        env=ENV, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    pilot = subprocess.Popen(
        [sys.executable, "-m", "autopilot", "fly", str(mission), "--output", "ardupilot-lua",
         "--connect", f"udpin:127.0.0.1:{port}", "--log", str(tmp_path / "run"), "--json"],
        env=ENV, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        hb = _wait_for(gcs, lambda m: m.get_type() == "HEARTBEAT", "the FC's heartbeat")
        for msg_id, hz in ((M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 10),
                           (M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, 100)):
            gcs.send(gcs.mav.command_long_encode(hb.get_srcSystem(), hb.get_srcComponent(),
                                                 M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id,
                                                 1e6 / hz, 0, 0, 0, 0, 0))
        seen: list[Any] = []
        _wait_for(gcs, lambda m: m.get_type() == "LOCAL_POSITION_NED" and m.z < -1.5,
                  "the vehicle airborne", seen)
        pilot.send_signal(signal.SIGKILL)
        pilot.wait(timeout=10)
        servo = [m for m in seen if m.get_type() == "SERVO_OUTPUT_RAW"]
        killed = len(servo)
        deadline = time.monotonic() + WAIT
        while time.monotonic() < deadline and len(servo) < killed + 200:  # 2 s at 100 Hz
            servo += [m for m in gcs.recv(0.5) if m.get_type() == "SERVO_OUTPUT_RAW"]
    finally:
        stop(pilot, sitl)
        gcs.close()
    safe = [1000, 1000, 1500, 1500, 1500, 1500]  # thrust minimum, tilts at trim
    pwm = [(m.time_usec, [getattr(m, f"servo{i}_raw") for i in range(1, 7)]) for m in servo]
    first_safe = max(i for i, (_t, p) in enumerate(pwm) if p != safe) + 1
    assert len(pwm) - first_safe >= 50  # safe, and they stay so (0.5 s of samples)
    # the last command the script obeyed: where the outputs last moved before going safe
    last = max(i for i in range(first_safe) if i == 0 or pwm[i][1] != pwm[i - 1][1])
    assert pwm[last][1][:2] != safe[:2]  # the fans were running when the commands stopped
    frozen_us = pwm[first_safe][0] - pwm[last][0]
    # the script's DD_TIMEOUT_MS, its 2 ms update and the override's 400 Hz loop, plus one
    # 10 ms sample of the stream on each side
    assert frozen_us <= (TIMEOUT_MS + 2 + 2 * LOOP_MS + 2 * 10) * 1000, frozen_us
    # the autopilot's log holds its commands up to the kill
    assert sum(m.get_type() == "SET_ACTUATOR_CONTROL_TARGET"
               for m in read_tlog(tmp_path / "run" / "autopilot.tlog")) > 100
