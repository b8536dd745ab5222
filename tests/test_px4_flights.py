"""Each PX4 output profile flown end to end against the personality of its firmware, and the
refusals of the profiles a firmware does not take (separate processes over UDP).

The position stamps are not skewed yet (the personalities' ``stream_phases_ms`` is 0 until the
autopilot pairs states by age); the lead switches the skew on after merging.
"""

from __future__ import annotations

import json
import struct
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from processes import ENV, ROOT, dualduct, fly_short, read_tlog, short_mission, stop
from pymavlink import mavutil

from autopilot.wire.addresses import free_udp_port

pytestmark = pytest.mark.process
M = mavutil.mavlink


def summary(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text())


def test_actuator_target_flies_px4_113(tmp_path: Path) -> None:
    s = summary(fly_short(tmp_path, "--firmware", "px4-1.13", "--output", "actuator-target",
                          "--no-report"))
    assert s["passed"], s["failures"]
    assert "(px4-1.13)" in s["sitl"]


def test_px4_actuator_set_flies_px4_114_with_the_keepalive(tmp_path: Path) -> None:
    folder = fly_short(tmp_path, "--firmware", "px4-1.14", "--output", "px4-actuator-set",
                       "--no-report")
    s = summary(folder)
    assert s["passed"], s["failures"]
    assert s["firmware_version"] == "PX4 1.14.0"  # asked in setup, and flown
    sent = [m for m in read_tlog(folder / "autopilot.tlog")
            if m.get_type() in ("SET_POSITION_TARGET_LOCAL_NED", "COMMAND_LONG")]
    keepalives = [m.time_boot_ms for m in sent if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]
    commands = [m for m in sent if m.get_type() == "COMMAND_LONG"
                and m.command == M.MAV_CMD_DO_SET_ACTUATOR]
    assert len(commands) > 1000
    gaps = [b - a for a, b in zip(keepalives, keepalives[1:], strict=False)]
    assert keepalives and max(gaps) <= 100  # ms of state time: 10 Hz, PX4 wants > 2 Hz
    # lockstep stays deterministic on this personality: the same flight again
    (tmp_path / "again").mkdir()
    again = summary(fly_short(tmp_path / "again", "--firmware", "px4-1.14", "--output",
                              "px4-actuator-set", "--no-report"))
    def flown(metrics: dict) -> dict:  # less the controller's wall-clock step time
        return {k: v for k, v in metrics.items() if not k.endswith("_us")}

    assert flown(again["metrics"]) == flown(s["metrics"]) and len(flown(s["metrics"])) > 10


def test_actuator_target_on_px4_114_is_refused_with_exit_2_and_what_to_change(tmp_path: Path
                                                                              ) -> None:
    r = dualduct("sim", str(short_mission(tmp_path)), "--firmware", "px4-1.14", "--output",
                 "actuator-target", "--log", str(tmp_path / "run"), "--no-report", timeout=120)
    assert r.returncode == 2, r.stdout[-2000:] + r.stderr[-2000:]
    assert "offboard mode refused: TEMPORARILY_REJECTED (FC: Switching to Offboard is " \
           "currently not available); to fix: PX4 sees no offboard setpoint stream: on PX4 " \
           "v1.14+ fly --output px4-actuator-set" in r.stdout
    s = summary(tmp_path / "run")
    assert s["refused"] == {"command": "MAV_CMD_DO_SET_MODE", "result": "TEMPORARILY_REJECTED",
                            "fc": "Switching to Offboard is currently not available",
                            "remedy": s["refused"]["remedy"]}


def test_px4_actuator_set_on_px4_113_is_refused_before_arming_naming_the_version(
        tmp_path: Path) -> None:
    """v1.13 would take the keepalive as the offboard signal and arm, but drive none of the
    six outputs with DO_SET_ACTUATOR (AUX1-3 of control group 3 there): the autopilot asks the
    firmware version in setup and refuses, exit 2, before any mode change or arming."""
    r = dualduct("sim", str(short_mission(tmp_path)), "--firmware", "px4-1.13", "--output",
                 "px4-actuator-set", "--log", str(tmp_path / "run"), "--no-report", timeout=120)
    assert r.returncode == 2, r.stdout[-2000:] + r.stderr[-2000:]
    assert "px4-actuator-set needs PX4 v1.14 or newer (actuator-set output functions); the " \
           "flight controller runs PX4 v1.13.3: use --output actuator-target" in r.stdout
    s = summary(tmp_path / "run")
    assert s["firmware_refused"] and s["firmware_version"] == "PX4 1.13.3"
    assert any(e.endswith("firmware PX4 1.13.3") for e in s["events"])
    sent = [m for m in read_tlog(tmp_path / "run" / "autopilot.tlog")
            if m.get_type() == "COMMAND_LONG"]
    assert M.MAV_CMD_REQUEST_MESSAGE in {m.command for m in sent}
    assert not {M.MAV_CMD_COMPONENT_ARM_DISARM, M.MAV_CMD_DO_SET_MODE} & {m.command for m in sent}
    beats = [m for m in read_tlog(tmp_path / "run" / "sitl.tlog")
             if m.get_type() == "HEARTBEAT"]
    assert beats and not any(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED for m in beats)


def _sitl_with_gcs(firmware: str, mission: Path) -> tuple[subprocess.Popen, Any, int]:
    """A lockstep SITL of ``firmware`` with a ground-station link: (SITL, the GCS connection,
    the companion port to fly on)."""
    companion, ground = free_udp_port(), free_udp_port()
    sitl = subprocess.Popen(
        [sys.executable, "-m", "autopilot", "sitl", "--firmware", firmware, "--mission",
         str(mission), "--companion", f"udpout:127.0.0.1:{companion}", "--gcs",
         f"udpout:127.0.0.1:{ground}", "--lockstep", "--exit-with-parent", "--quiet"],
        env=ENV, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{ground}", source_system=255,
                                     source_component=M.MAV_COMP_ID_MISSIONPLANNER)
    return sitl, gcs, companion


def _set_int_param(gcs: Any, name: str, value: int) -> None:
    """PARAM_SET of an INT32 as a GCS sends it (pymavlink param_set_send, bytewise), checked
    against the PARAM_VALUE answer."""
    wire = struct.unpack("<f", struct.pack("<i", value))[0]
    gcs.param_set_send(name, wire, M.MAV_PARAM_TYPE_INT32)
    answer = gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=10,
                            condition=f"PARAM_VALUE.param_id=='{name}'")
    assert answer is not None and answer.param_value == wire


def test_a_parameter_set_by_a_gcs_changes_what_px4_114_arms_with(tmp_path: Path) -> None:
    """COM_RC_IN_MODE set back to PX4's default (3) over MAVLink, the way a GCS does it:
    arming then needs a GCS link, and one GCS HEARTBEAT gives it."""
    mission = short_mission(tmp_path)
    sitl, gcs, companion = _sitl_with_gcs("px4-1.14", mission)
    try:
        assert gcs.wait_heartbeat(timeout=20) is not None
        _set_int_param(gcs, "COM_RC_IN_MODE", 3)
        fly = ("fly", str(mission), "--connect", f"udpin:127.0.0.1:{companion}", "--output",
               "px4-actuator-set", "--no-report")
        r = dualduct(*fly, "--log", str(tmp_path / "refused"), timeout=120)
        assert r.returncode == 2, r.stdout[-2000:]
        assert "arming refused: TEMPORARILY_REJECTED (FC: Preflight Fail: No connection to the " \
               "ground control station; Arming denied: Resolve system health failures first)" \
               in r.stdout
        assert "set COM_RC_IN_MODE=4 (no RC) and NAV_DLL_ACT=0" in r.stdout
        gcs.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        r = dualduct(*fly, "--log", str(tmp_path / "flown"), timeout=120)
        assert r.returncode == 0, r.stdout[-2000:]
    finally:
        gcs.close()
        stop(sitl)


def test_px4_113_with_the_default_com_rcl_except_is_refused_and_with_4_flies(
        tmp_path: Path) -> None:
    """PX4 1.13 without RC (docs/firmware/px4.md PX4-RC-1..4): with PX4's default
    COM_RCL_EXCEPT the SITL flies the RC-loss action instead of OFFBOARD and ``dualduct fly``
    refuses before any mode or arm command, naming the parameter; with 4 it flies."""
    mission = short_mission(tmp_path)
    sitl, gcs, companion = _sitl_with_gcs("px4-1.13", mission)
    try:
        assert gcs.wait_heartbeat(timeout=20) is not None
        _set_int_param(gcs, "COM_RCL_EXCEPT", 0)  # PX4's default: a fresh board
        fly = ("fly", str(mission), "--connect", f"udpin:127.0.0.1:{companion}", "--output",
               "actuator-target", "--no-report")
        r = dualduct(*fly, "--log", str(tmp_path / "refused"), timeout=120)
        assert r.returncode == 2, r.stdout[-2000:]
        assert "set COM_RCL_EXCEPT=4 (bit 2 Offboard; now 0)" in r.stdout
        summary = json.loads((tmp_path / "refused" / "summary.json").read_text())
        assert summary["setup_refused"] and not summary["completed"]
        sent = {m.command for m in read_tlog(tmp_path / "refused" / "autopilot.tlog")
                if m.get_type() == "COMMAND_LONG"}
        assert not {M.MAV_CMD_COMPONENT_ARM_DISARM, M.MAV_CMD_DO_SET_MODE} & sent
        _set_int_param(gcs, "COM_RCL_EXCEPT", 4)  # the documented setup
        r = dualduct(*fly, "--log", str(tmp_path / "flown"), timeout=120)
        assert r.returncode == 0, r.stdout[-2000:]
        flown = json.loads((tmp_path / "flown" / "summary.json").read_text())
        assert "FC parameters COM_RCL_EXCEPT=4, COM_RC_IN_MODE=0" in " ".join(flown["events"])
    finally:
        gcs.close()
        stop(sitl)
