"""PX4 1.13 without RC, end to end (docs/firmware/px4.md PX4-RC-1..4): with PX4's default
COM_RCL_EXCEPT the SITL flies the RC-loss action instead of OFFBOARD and ``dualduct fly``
refuses before arming, naming the parameter; with the documented value it flies."""

from __future__ import annotations

import json
import struct
import subprocess
import sys
from pathlib import Path

import pytest
from processes import ENV, ROOT, dualduct, read_tlog, short_mission, stop
from pymavlink import mavutil

from autopilot.wire.addresses import free_udp_port

pytestmark = pytest.mark.process
M = mavutil.mavlink


def test_px4_113_with_the_default_com_rcl_except_is_refused_and_with_4_flies(
        tmp_path: Path) -> None:
    mission = short_mission(tmp_path)
    companion, ground = free_udp_port(), free_udp_port()
    sitl = subprocess.Popen(
        [sys.executable, "-m", "autopilot", "sitl", "--firmware", "px4-1.13", "--mission",
         str(mission), "--companion", f"udpout:127.0.0.1:{companion}", "--gcs",
         f"udpout:127.0.0.1:{ground}", "--lockstep", "--exit-with-parent", "--quiet"],
        env=ENV, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{ground}", source_system=255,
                                     source_component=M.MAV_COMP_ID_MISSIONPLANNER)

    def set_rcl_except(value: int) -> None:
        wire = struct.unpack("<f", struct.pack("<i", value))[0]
        gcs.param_set_send("COM_RCL_EXCEPT", wire, M.MAV_PARAM_TYPE_INT32)
        answer = gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=10,
                                condition="PARAM_VALUE.param_id=='COM_RCL_EXCEPT'")
        assert answer is not None and answer.param_value == wire

    try:
        assert gcs.wait_heartbeat(timeout=20) is not None
        set_rcl_except(0)  # PX4's default: a fresh board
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
        set_rcl_except(4)  # the documented setup
        r = dualduct(*fly, "--log", str(tmp_path / "flown"), timeout=120)
        assert r.returncode == 0, r.stdout[-2000:]
        flown = json.loads((tmp_path / "flown" / "summary.json").read_text())
        assert "FC parameters COM_RCL_EXCEPT=4, COM_RC_IN_MODE=0" in " ".join(flown["events"])
    finally:
        gcs.close()
        stop(sitl)
