"""Faults between and inside the two processes: telemetry freeze, link faults, blackouts.

Every flight here is ``dualduct sim`` as a separate process: the SITL child, the autopilot and,
with link faults, a ``dualduct proxy`` child between them, over UDP on 127.0.0.1. Missions are
short versions of the shipped ones (same airframe, gains, noise and acceptance). Reaction
times are read from the tlogs; the checks are on simulation time and on the order of events,
with wall-clock bounds only as generous timeouts.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
import yaml
from processes import ENV, ROOT, dualduct, read_tlog

from autopilot.tools.proxy import DirectionStats, FaultProxy, LinkFaults
from autopilot.wire.addresses import LinkError

pytestmark = pytest.mark.process  # real sockets and separate processes

HELIX = ROOT / "mission_files" / "helix.yaml"
BASE = HELIX if HELIX.exists() else ROOT / "mission_files" / "pitch_hover_30.yaml"


def derived_mission(tmp_path: Path, name: str, segments: list, sim: dict | None = None,
                    base: Path = ROOT / "mission_files" / "pitch_hover_30.yaml") -> Path:
    """A short mission with the gains, noise and acceptance of ``base``."""
    data = yaml.safe_load(base.read_text())
    data["name"] = name
    data["segments"] = segments
    data.setdefault("sim", {}).update(sim or {})
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def sim_time_of(msgs: list, index: int) -> float:
    """Simulation time [s] at ``msgs[index]``: the newest ATTITUDE logged before it."""
    for m in reversed(msgs[:index + 1]):
        if m.get_type() == "ATTITUDE":
            return m.time_boot_ms / 1000.0
    return 0.0


HOVER_SEGMENTS = [{"takeoff": {"altitude_m": 2.0, "duration_s": 4.0}},
                  {"hold": {"position_m": [0, 0, -2.0], "attitude_deg": [0, 10, 0],
                            "transition_s": 4.0, "duration_s": 8.0}},
                  {"land": {"duration_s": 4.0, "level_s": 3.0}}]


def test_telemetry_freeze_triggers_the_autopilot_failsafe_and_control_resumes(tmp_path):
    freeze = {"start_s": 5.0, "duration_s": 1.0}
    mission = derived_mission(tmp_path, "freeze", HOVER_SEGMENTS,
                              {"faults": {"telemetry_freeze": [freeze]}})
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # the SITL's GCS stream: the truth
    gcs.bind(("127.0.0.1", 0))
    run = tmp_path / "run"
    r = dualduct("sim", str(mission), "--log", str(run), "--json",
                 "--gcs", f"udpout:127.0.0.1:{gcs.getsockname()[1]}")
    gcs.close()
    summary = json.loads(r.stdout)
    events = summary["events"]
    assert r.returncode == 0, (summary["failures"], events)
    assert summary["passed"] and summary["completed"]
    assert summary["telemetry_failsafes"] == 1
    lost = next(i for i, e in enumerate(events) if "telemetry lost" in e)
    back = next(i for i, e in enumerate(events) if "telemetry back: control resumed" in e)
    assert lost < back
    t_back = float(events[back].split("=", 1)[1].split()[0])
    end = freeze["start_s"] + freeze["duration_s"]
    assert end - 0.05 <= t_back <= end + 0.05  # the first state after the window (sim time)
    # the companion got no state inside the window; the GCS did, and physics went on
    sitl = read_tlog(run / "sitl.tlog")
    in_window = [m for m in sitl if m.get_type() in ("ATTITUDE", "LOCAL_POSITION_NED")
                 and freeze["start_s"] + 0.01 < m.time_boot_ms / 1000.0 < end - 0.01]
    assert not in_window
    truth = [m for m in read_tlog(run / "sitl-gcs.tlog") if m.get_type() == "LOCAL_POSITION_NED"]
    window = [m for m in truth if freeze["start_s"] <= m.time_boot_ms / 1000.0 <= end]
    assert len(window) >= 8  # 10 Hz GCS stream through the 1 s window
    assert min(-m.z for m in window) > 1.0  # still flying: no drop towards the ground
    assert max(abs(m.vz) for m in window) < 1.0
    # the autopilot's failsafe commands were valid and reached the SITL: no offboard loss
    assert "failsafes 0" in summary["sitl"]
    assert any(m.get_type() == "STATUSTEXT" and "telemetry lost" in m.text
               for m in read_tlog(run / "autopilot.tlog"))


def _udp_pair() -> tuple[socket.socket, socket.socket]:
    a = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    b = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for s in (a, b):
        s.bind(("127.0.0.1", 0))
        s.settimeout(5.0)
    return a, b


@contextmanager
def _proxied(faults: LinkFaults, seed: int) -> Iterator[tuple[socket.socket, socket.socket,
                                                            FaultProxy]]:
    """Two loopback sockets with a running fault proxy between them; all closed after."""
    near, far = _udp_pair()
    proxy = FaultProxy(("127.0.0.1", 0), far.getsockname(), faults, seed=seed)
    thread = proxy.start_thread()
    try:
        yield near, far, proxy
    finally:
        proxy.stop()
        thread.join(5)
        proxy.close()
        near.close()
        far.close()


def _recv_until(sock: socket.socket, n: int, idle: float = 0.5) -> list[bytes]:
    """Receive until ``n`` datagrams came or nothing came for ``idle`` s (bounded)."""
    out: list[bytes] = []
    sock.settimeout(idle)
    while len(out) < n:
        try:
            out.append(sock.recv(65535))
        except TimeoutError:
            break
    return out


def _through(sock: socket.socket, st: DirectionStats, n: int, out: list[bytes]) -> list[bytes]:
    """``out`` and what ``sock`` receives until the proxy has handled all ``n`` datagrams of
    direction ``st`` (each sent, copies counted, or lost: held and delayed ones lower the sum)
    and all it sent arrived. A bounded wait on the proxy's counters, not on a quiet spell,
    which a proxy thread descheduled on a loaded machine makes too."""
    deadline = time.monotonic() + 20.0
    sock.settimeout(0.05)
    while not (st.received == n and st.lost + st.sent - st.duplicated == n
               and len(out) == st.sent):
        assert time.monotonic() < deadline, (len(out), st)
        try:
            out.append(sock.recv(65535))
        except TimeoutError:
            pass
    return out


def test_fault_proxy_counts_every_datagram_both_ways_with_seeded_faults():
    faults = LinkFaults(loss=0.1, jitter_ms=5.0, duplicate=0.05, reorder=0.05)
    with _proxied(faults, seed=7) as (near, far, proxy):
        n = 400
        got: list[bytes] = []
        for i in range(n):  # near -> far, read as we go so no socket buffer overflows
            near.sendto(i.to_bytes(4, "big"), proxy.listen_address)
            if i % 40 == 39:
                got += _recv_until(far, n * 2, idle=0.05)
        up = proxy.stats["to_far"]
        got = _through(far, up, n, got)
        assert up.received == n
        assert up.lost + up.sent - up.duplicated == n  # every datagram accounted for
        assert len(got) == up.sent
        assert 20 <= up.lost <= 70 and up.duplicated >= 5 and up.reordered >= 5
        seq = [int.from_bytes(g, "big") for g in got]
        assert seq != sorted(seq)  # jitter and holds reordered some
        assert len(set(seq)) == n - up.lost
        # the far side answers: back to the near peer through the same faults
        for i in range(100):
            far.sendto(b"r%d" % i, proxy.far_address)
        down = proxy.stats["to_near"]
        back = _through(near, down, 100, [])
        assert down.received == 100 and len(back) == down.sent


def test_fault_proxy_blackout_drops_both_ways_and_then_forwards_again():
    with _proxied(LinkFaults(blackouts=((0.0, 0.3),)), seed=1) as (near, far, proxy):
        near.sendto(b"first", proxy.listen_address)  # starts the blackout clock
        deadline = time.monotonic() + 10.0
        while proxy.stats["to_far"].received < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert proxy.stats["to_far"].blacked_out == 1
        # after the window (bounded wait on the proxy's own counters)
        got: list[bytes] = []
        while not got and time.monotonic() < deadline:
            near.sendto(b"later", proxy.listen_address)
            got = _recv_until(far, 1, idle=0.1)
        assert got == [b"later"]
        assert proxy.stats["to_far"].blacked_out >= 1


def test_proxy_refuses_remote_addresses_without_the_flag_and_warns_with_it():
    with pytest.raises(LinkError, match="loopback"):
        FaultProxy(("0.0.0.0", 0), ("127.0.0.1", 9))
    r = dualduct("proxy", "--listen", "0.0.0.0:0", "--to", "127.0.0.1:9", "--duration", "0.1")
    assert r.returncode == 2 and "loopback" in r.stderr and "Traceback" not in r.stderr
    r = dualduct("proxy", "--listen", "0.0.0.0:0", "--to", "127.0.0.1:9", "--duration", "0.1",
                 "--allow-remote", "--quiet")
    assert r.returncode == 0 and "warning" in r.stderr
    r = dualduct("proxy", "--listen", "127.0.0.1:0", "--to", "127.0.0.1:9", "--loss", "1.5")
    assert r.returncode == 2 and "loss" in r.stderr


def test_helix_keeps_its_acceptance_through_loss_jitter_duplication_and_reordering(tmp_path):
    seg = ([{"takeoff": {"altitude_m": 2.0, "duration_s": 4.0}},
            {"helix": {"radius_m": 1.0, "rate_rad_s": 0.1, "climb_m_s": 0.1,
                       "attitude_deg": [0, 15, 0], "duration_s": 14.0, "ramp_s": 3.0,
                       "direction": "ccw", "transition_s": 4.0}},
            {"land": {"duration_s": 5.0, "level_s": 3.0}}] if BASE == HELIX else HOVER_SEGMENTS)
    mission = derived_mission(tmp_path, "faulty_link", seg, base=BASE)
    # the tracking acceptance is what this link must keep; the answers' jitter and losses make
    # the tilt commands busier (RMS about 1.5x the slew rate here, 0.23x on a clean link), so
    # the command-rate criterion is not part of it
    data = yaml.safe_load(mission.read_text())
    data["acceptance"].update(tilt_rate_p99_share=1e9, tilt_rate_rms_share=1e9)
    mission.write_text(yaml.safe_dump(data))
    r = dualduct("sim", str(mission), "--realtime", "--log", str(tmp_path / "run"), "--json",
                 "--loss", "0.1", "--jitter", "20", "--duplicate", "0.01", "--reorder", "0.02",
                 "--fault-seed", "3")
    summary = json.loads(r.stdout)
    assert r.returncode == 0, (summary["failures"], summary["events"])
    assert summary["passed"] and summary["completed"]
    faults = summary["link_faults"]
    for direction in ("to_far", "to_near"):
        d = faults[direction]
        assert d["received"] > 1000
        assert 0.07 < d["lost"] / d["received"] < 0.13
        assert d["duplicated"] > 0 and d["reordered"] > 0 and d["delay_ms_max"] > 15
    assert summary["telemetry_failsafes"] == 0 and "failsafes 0" in summary["sitl"]


@pytest.mark.parametrize("action", ["hold-trim"])
def test_one_second_blackout_trips_both_failsafes_at_their_times_and_recovers(tmp_path, action):
    segments = [{"takeoff": {"altitude_m": 2.0, "duration_s": 3.0}},
                {"hold": {"position_m": [0, 0, -2.0], "attitude_deg": [0, 0, 0],
                          "transition_s": 1.0, "duration_s": 7.0}},
                {"land": {"duration_s": 4.0, "level_s": 1.0}}]
    mission = derived_mission(tmp_path, "blackout", segments,
                              {"failsafe": {"offboard_loss_timeout_s": 0.5, "action": action}})
    run = tmp_path / "run"
    r = dualduct("sim", str(mission), "--realtime", "--log", str(run), "--json",
                 "--blackout", "6:1", "--telemetry-timeout", "0.3")
    summary = json.loads(r.stdout)
    events = summary["events"]
    assert summary["completed"], (summary["failures"], events)
    assert summary["link_faults"]["to_far"]["blacked_out"] > 0
    assert summary["link_faults"]["to_near"]["blacked_out"] > 0
    # autopilot: telemetry-loss failsafe once, after its 0.3 s timeout, then control again
    assert summary["telemetry_failsafes"] == 1
    pilot = read_tlog(run / "autopilot.tlog")
    fs = next(i for i, m in enumerate(pilot) if m.get_type() == "STATUSTEXT"
              and "telemetry lost" in m.text)
    last_state = max(i for i, m in enumerate(pilot[:fs]) if m.get_type() == "ATTITUDE")
    pilot_reaction = pilot[fs]._timestamp - pilot[last_state]._timestamp  # its clock: wall
    assert pilot_reaction >= 0.3
    assert "telemetry back: control resumed" in " ".join(events)
    # SITL: offboard-loss failsafe 0.5 s of simulation time after the last command
    sitl = read_tlog(run / "sitl.tlog")
    fs = next(i for i, m in enumerate(sitl) if m.get_type() == "STATUSTEXT"
              and "Failsafe: offboard lost" in m.text)
    last_cmd = max(i for i, m in enumerate(sitl[:fs])
                   if m.get_type() == "SET_ACTUATOR_CONTROL_TARGET")
    sitl_reaction = sim_time_of(sitl, fs) - sim_time_of(sitl, last_cmd)
    assert 0.5 - 0.03 <= sitl_reaction <= 0.5 + 0.03
    assert any(m.get_type() == "STATUSTEXT" and "regained" in m.text for m in sitl[fs:])
    # held in the air at trim through the blackout, then the mission went on to touch down
    heights = [-m.z for m in sitl[fs:] if m.get_type() == "LOCAL_POSITION_NED"][:250]
    assert min(heights) > 1.0
    assert "touchdown: disarming" in " ".join(events)
    print(f"blackout: autopilot reaction {pilot_reaction:.3f} s wall, SITL reaction "
          f"{sitl_reaction:.3f} s sim")


def test_lockstep_sim_passes_the_fault_flags_to_a_proxy_child(tmp_path):
    """A plain relay in lockstep: the proxy is in the path and nothing is lost."""
    mission = derived_mission(tmp_path, "relay", HOVER_SEGMENTS)
    r = dualduct("sim", str(mission), "--log", str(tmp_path / "run"), "--json",
                 "--delay", "0.5", "--fault-seed", "1")
    summary = json.loads(r.stdout)
    assert r.returncode == 0, summary["failures"]
    lf = summary["link_faults"]
    assert lf["faults"]["delay_ms"] == 0.5 and summary["fault_seed"] == 1
    assert lf["to_far"]["sent"] == lf["to_far"]["received"] > 1000
    assert (tmp_path / "run" / "proxy.out").read_text().startswith("proxy: ")




def _flown_sim_seconds(tlog: Path) -> float:
    """Simulation time [s] of the newest ATTITUDE in a tlog still being written (0 if none)."""
    if not tlog.exists():
        return 0.0
    stamps = [m.time_boot_ms for m in read_tlog(tlog) if m.get_type() == "ATTITUDE"]
    return max(stamps, default=0) / 1000.0


def _sitl_child(pid: int) -> int:
    """The ``python -m sitl`` child of a ``dualduct sim`` process (Linux /proc)."""
    for child in Path(f"/proc/{pid}/task/{pid}/children").read_text().split():
        if b"sitl" in Path(f"/proc/{child}/cmdline").read_bytes().split(b"\0"):
            return int(child)
    raise AssertionError("no SITL child")


def test_a_lockstep_sitl_held_up_is_no_telemetry_loss(tmp_path):
    """A loaded machine holds the lockstep SITL up for longer than the telemetry timeout: no
    simulated time passes, so the autopilot must not fly trim into the frozen world. With the
    ArduPilot Lua driver, which takes every command it is sent, trim would fly at the next
    step: the flight must be the very flight of an undisturbed run."""
    segments = [{"takeoff": {"altitude_m": 1.0, "duration_s": 2.0}},
                {"hold": {"position_m": [0, 0, -1.0], "attitude_deg": [0, 10, 0],
                          "transition_s": 1.0, "duration_s": 20.0}},
                {"land": {"duration_s": 3.0, "level_s": 1.0}}]
    mission = derived_mission(tmp_path, "held_up", segments)
    args = ("--output", "ardupilot-lua", "--json", "--no-report")
    clean = dualduct("sim", str(mission), "--log", str(tmp_path / "clean"), *args)
    assert clean.returncode == 0, clean.stdout[-2000:]

    run = tmp_path / "held"
    proc = subprocess.Popen([sys.executable, "-m", "autopilot", "sim", str(mission), "--log",
                             str(run), *args], stdout=subprocess.PIPE, text=True, env=ENV,
                            cwd=ROOT)
    try:
        deadline = time.monotonic() + 120.0
        while _flown_sim_seconds(run / "sitl.tlog") < 5.0:  # in the hold, past take-off
            assert proc.poll() is None and time.monotonic() < deadline, "no flight"
            time.sleep(0.05)
        sitl = _sitl_child(proc.pid)
        held_at = _flown_sim_seconds(run / "sitl.tlog")
        os.kill(sitl, signal.SIGSTOP)
        time.sleep(0.8)  # the fault itself: longer than the 0.3 s telemetry timeout
        os.kill(sitl, signal.SIGCONT)
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    summary = json.loads(out)
    assert proc.returncode == 0, (summary["failures"], summary["events"])
    assert held_at < 23.0  # the hold-up fell inside the flight
    assert summary["telemetry_failsafes"] == 0
    assert not [e for e in summary["events"] if "telemetry lost" in e]
    assert summary["metrics"] == json.loads(clean.stdout)["metrics"] | {
        "controller_step_median_us": summary["metrics"]["controller_step_median_us"]}
