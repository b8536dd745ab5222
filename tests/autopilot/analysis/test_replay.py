"""``dualduct replay``: shadow mode on our own runs (real ``dualduct sim`` subprocesses), on
damaged and foreign logs, and re-publishing to a pymavlink listener on a real UDP port."""

from __future__ import annotations

import json
import shutil
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from processes import (
    ENV,
    ROOT,
    SHARED_LOG_NAMES,
    dualduct,
    fly_short,
    packet_offsets,
    shared_log,
    short_mission,
)

from autopilot.analysis.replay import compare_commands, shadow
from autopilot.logs import read_log, scan_tlog

pytestmark = pytest.mark.process  # real sockets and separate processes

SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)  # Linux: arrival stamps, ns


def replay_json(*args: str) -> dict:
    r = dualduct("replay", *args, "--json")
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_shadow_replay_reproduces_our_own_run(flown_run):
    result = replay_json(str(flown_run / "autopilot.tlog"))  # mission found via summary.json
    summary = json.loads((flown_run / "summary.json").read_text())
    c = result["commands"]
    assert result["reference"] == "mission"
    assert c["profile"] == "actuator-target"
    assert c["compared"] == result["steps"] > 1000
    assert c["max_abs_diff_wire"] <= 1e-9 and c["match"]
    for key in ("samples", "rms_position_m", "max_position_m", "rms_attitude_deg",
                "saturation_share", "final_rho_hat"):
        assert result["tracking"][key] == pytest.approx(summary["metrics"][key], rel=1e-12)
    assert result["timing"]["logged_loop"]["command_latency_median_us"] > 0


def test_a_late_state_replays_with_its_logged_age(tmp_path):
    """With 8 ms of sensor latency the states are 8 ms old and the prediction moves them: our
    log keeps each step's age (NAMED_VALUE_FLOAT age_us), and the replay feeds it back."""
    data = yaml.safe_load(short_mission(tmp_path).read_text())
    data["sim"].setdefault("sensors", {})["latency_s"] = 0.008
    late = tmp_path / "late.yaml"
    late.write_text(yaml.safe_dump(data))
    folder = tmp_path / "late-run"
    r = dualduct("sim", str(late), "--log", str(folder), "--json", "--no-report", timeout=120)
    assert r.returncode in (0, 1), r.stderr[-2000:]
    result = replay_json(str(folder / "autopilot.tlog"), "--mission", str(late))
    c = result["commands"]
    assert c["compared"] == result["steps"] > 1000
    assert c["match"] and c["max_abs_diff_wire"] <= 1e-9
    ages = read_log(folder / "autopilot.tlog").named["age_us"][1]
    assert np.median(ages) == 8000.0
    # without the ages (age 0 for every state) the prediction differs: the age is what it used
    run = shadow(folder / "autopilot.tlog", late)
    run.data.named.pop("age_us")
    assert not compare_commands(shadow(run.data, late))["match"]


def test_sitl_side_log_reproduces_the_same_commands(flown_run):
    c = replay_json(str(flown_run / "sitl.tlog"))["commands"]
    assert c["match"] and c["compared"] > 1000


def test_a_changed_controller_shows_up_as_differences(flown_run, tmp_path):
    data = yaml.safe_load(Path(json.loads((flown_run / "summary.json").read_text())
                               ["mission_file"]).read_text())
    data["controller"]["L2"] = [x * 1.5 for x in data["controller"]["L2"]]
    changed = tmp_path / "changed.yaml"
    changed.write_text(yaml.safe_dump(data))
    c = replay_json(str(flown_run / "autopilot.tlog"), "--mission", str(changed))["commands"]
    assert not c["match"] and c["mismatched_steps"] > 100
    assert c["max_abs_diff_normalised"] > 1e-3
    assert c["first_mismatches"]


def test_log_targets_as_reference_track_like_the_mission(flown_run, tmp_path):
    """Without summary.json the reference comes from the logged targets (float32 on the wire)."""
    log = tmp_path / "autopilot.tlog"
    shutil.copy(flown_run / "autopilot.tlog", log)
    result = replay_json(str(log))
    assert result["reference"] == "log"
    mission = replay_json(str(flown_run / "autopilot.tlog"))
    # every replayed step scored, so compare the per-step error instead: same states and
    # references within float32, hence the same worst position error
    assert result["steps"] == mission["steps"]
    assert result["commands"]["compared"] == mission["steps"]
    assert result["commands"]["rms_diff_normalised"] < 0.05


@pytest.mark.parametrize("output", ["px4-actuator-set"])
def test_other_output_profiles_reproduce_too(tmp_path, output):
    folder = fly_short(tmp_path, "--output", output)
    c = replay_json(str(folder / "autopilot.tlog"))["commands"]
    assert c["profile"] == output and c["match"] and c["compared"] > 1000


def test_damaged_logs_replay_up_to_and_around_the_damage(flown_run, tmp_path):
    path = flown_run / "autopilot.tlog"
    blob = path.read_bytes()
    offsets = packet_offsets(path)
    rng = np.random.default_rng(11)
    shutil.copy(flown_run / "summary.json", tmp_path / "summary.json")
    cut = tmp_path / "autopilot.tlog"
    cut.write_bytes(blob[:offsets[len(offsets) * 2 // 3] + 8 + 9])
    r = replay_json(str(cut))
    assert r["log"]["damage"]["truncated_bytes"] == 17
    assert r["commands"]["match"] and r["commands"]["compared"] > 500
    spliced_dir = tmp_path / "spliced"
    spliced_dir.mkdir()
    shutil.copy(flown_run / "summary.json", spliced_dir / "summary.json")
    a, b = offsets[len(offsets) // 3] + 8 + 4, offsets[len(offsets) // 2]
    spliced = spliced_dir / "autopilot.tlog"
    spliced.write_bytes(blob[:a] + rng.integers(0, 256, 700, dtype=np.uint8).tobytes()
                        + blob[a:b] + rng.integers(0, 256, 50, dtype=np.uint8).tobytes()
                        + blob[b:])
    r = replay_json(str(spliced))
    assert r["log"]["damage"]["skipped_regions"] == 2
    assert r["commands"]["compared"] >= len(shadow(path).index) - 25
    # every step before the first damage reproduces; a state lost to the garbage changes the
    # adaptive law's history, so later steps may differ (they are still compared)
    cut_before = tmp_path / "before" / "autopilot.tlog"
    cut_before.parent.mkdir()
    cut_before.write_bytes(blob[:a])
    t_damage = shadow(cut_before, flown_run.parent / "short_hover.yaml").log.t[-1]
    first = r["commands"]["first_mismatches"]
    assert not first or first[0]["t_s"] >= t_damage - 1e-9


@pytest.mark.parametrize("name", SHARED_LOG_NAMES)
def test_every_shared_log_replays_or_names_what_it_lacks(name):
    path = shared_log(name)
    r = dualduct("replay", str(path), "--json")
    assert "Traceback" not in r.stderr
    if name == "mavlink_log_tlog_data_0.tlog":
        assert r.returncode == 2
        assert r.stderr.count("\n") == 1 and "LOCAL_POSITION_NED" in r.stderr
        return
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout)
    assert result["reference"] == "hold" and result["steps"] >= 10
    assert result["tracking"]["samples"] == result["steps"]
    assert result["commands"]["compared"] == 0


def test_republish_at_10x_delivers_the_same_messages_in_order_and_time(tmp_path):
    """The listener is a plain socket with room for the whole log and the kernel's arrival
    stamps: at 10x the log arrives at ~1200 datagrams/s, so a listener descheduled for a fifth
    of a second (a loaded machine) overflowed the default buffer or stamped late on reading."""
    log = shared_log("mavlink_log_tlog_data_0.tlog")  # 11.5 s of real ArduSub traffic
    records, _ = scan_tlog(log)
    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)  # the kernel caps it
    listener.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
    listener.bind(("127.0.0.1", 0))  # bound before the child sends: no port to race for
    listener.settimeout(1.0)
    try:
        child = subprocess.Popen(
            [sys.executable, "-m", "autopilot", "replay", str(log), "--to",
             f"udpout:127.0.0.1:{listener.getsockname()[1]}", "--speed", "10"], env=ENV,
            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        got: list[tuple[float, bytes]] = []  # (s, kernel arrival stamp), one packet each
        deadline = time.monotonic() + 60.0
        while len(got) < len(records) and time.monotonic() < deadline:
            try:
                data, ancillary, _, _ = listener.recvmsg(65535, socket.CMSG_SPACE(16))
            except TimeoutError:
                if child.poll() is not None:
                    break
                continue
            sec, nsec = struct.unpack("qq", ancillary[0][2][:16])
            got.append((sec + nsec * 1e-9, data))
        out, err = child.communicate(timeout=60)
    finally:
        listener.close()
    assert child.returncode == 0, err
    assert "re-publishing" in err and "/ 11." in err
    assert [raw for _, raw in got] == [raw for _, _, raw in records]
    sent_span = (records[-1][0] - records[0][0]) * 1e-6 / 10.0
    recv = np.array([t for t, _ in got]) - got[0][0]
    want = (np.array([s for s, _, _ in records]) - records[0][0]) * 1e-6 / 10.0
    assert abs(recv[-1] - sent_span) <= 0.2 * sent_span
    assert np.max(np.abs(recv - want)) <= 0.2 * sent_span
