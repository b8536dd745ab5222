"""Crash safety: SIGKILL of the SITL mid-flight.

``dualduct fly`` and a lockstep ``python -m sitl`` run as separate processes over UDP on
127.0.0.1. Once the vehicle is airborne the SITL is killed; the autopilot must enter its
telemetry-loss failsafe, abort by itself ("link lost") with a summary, and both tlogs must be
readable (by pymavlink and ``dualduct report``), the SITL's up to at most 0.5 s before the
kill. Waits are bounded condition waits.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import pytest
from processes import ENV, ROOT, read_tlog, stop

from autopilot.wire.addresses import free_udp_port
from autopilot.wire.endpoint import MavLink

pytestmark = pytest.mark.process  # real sockets and separate processes

WAIT = 60.0  # s, bound of every wall-clock wait
MAX_LOST_S = 0.5  # s, the most of the SITL's tlog a SIGKILL may lose


def test_killing_the_sitl_triggers_the_autopilot_failsafe_and_a_bounded_abort(tmp_path):
    mission = ROOT / "mission_files" / "pitch_hover_30.yaml"
    port, gcs_port = free_udp_port(), free_udp_port()
    gcs = MavLink(f"udpin:127.0.0.1:{gcs_port}", 255, 190)
    sitl_dir, run = tmp_path / "sitl", tmp_path / "run"
    sitl = subprocess.Popen([sys.executable, "-m", "sitl", "--mission", str(mission),
                             "--companion", f"udpout:127.0.0.1:{port}",
                             "--gcs", f"udpout:127.0.0.1:{gcs_port}", "--lockstep",
                             "--log", str(sitl_dir), "--exit-with-parent"], env=ENV,
                            cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    pilot = subprocess.Popen([sys.executable, "-m", "autopilot", "fly", str(mission),
                              "--connect", f"udpin:127.0.0.1:{port}", "--log", str(run),
                              "--json"], env=ENV, cwd=tmp_path, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + WAIT
        while not any(m.get_type() == "LOCAL_POSITION_NED" and m.z < -1.5
                      for m in gcs.recv(0.2)):
            assert time.monotonic() < deadline, "the vehicle never got airborne"
            assert pilot.poll() is None and sitl.poll() is None
        killed_at = time.time()
        sitl.send_signal(signal.SIGKILL)
        sitl.wait(timeout=10)
        out, _ = pilot.communicate(timeout=WAIT)  # TimeoutExpired: it hangs (a bug)
    finally:
        stop(pilot, sitl)
        gcs.close()
    summary = json.loads(out)
    assert pilot.returncode == 1 and not summary["completed"]
    assert summary["reason"].startswith("link lost")
    assert summary == json.loads((run / "summary.json").read_text())
    events = summary["events"]
    lost = next(i for i, e in enumerate(events) if "telemetry lost" in e)
    aborted = next(i for i, e in enumerate(events) if "link lost" in e)
    assert summary["telemetry_failsafes"] == 1 and lost < aborted
    # both logs readable; the killed SITL's reaches to within 0.5 s of the kill
    sitl_log = read_tlog(sitl_dir / "sitl.tlog")
    assert sitl_log and killed_at - sitl_log[-1]._timestamp <= MAX_LOST_S
    assert len(sitl_log) > 1000
    report = subprocess.run([sys.executable, "-m", "autopilot", "report",
                             str(sitl_dir / "sitl.tlog"), "--json"], capture_output=True,
                            text=True, timeout=WAIT, env=ENV, cwd=ROOT)
    assert report.returncode == 0 and json.loads(report.stdout), report.stderr
    pilot_log = read_tlog(run / "autopilot.tlog")
    assert any(m.get_type() == "STATUSTEXT" and "telemetry lost" in m.text for m in pilot_log)
    # after the kill the autopilot sent only its failsafe trim (no NaN, thrust ramping down)
    after = [m for m in pilot_log if m.get_type() == "SET_ACTUATOR_CONTROL_TARGET"
             and m._timestamp > killed_at]
    assert after and all(0.0 <= m.controls[0] <= 1.0 for m in after)
    assert after[-1].controls[0] <= after[0].controls[0]
