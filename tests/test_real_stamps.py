"""Real stamps, real starts and the companion's own traffic, end to end.

Processes: ``dualduct sim`` (SITL child in lockstep) and, for skewed stamps, a SITL child whose
position stream is published 3 ms after the attitude (``tests/skewed_sitl.py``) flown by
``dualduct fly`` with the position asked for at half the attitude rate.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import pytest
import yaml
from processes import ENV, ROOT, dualduct, read_tlog, short_mission, stop

from autopilot.wire.addresses import free_udp_port
from autopilot.wire.output_profiles import PROFILE_CLASSES

pytestmark = pytest.mark.process

OFFSET = ("2.5", "0", "40")  # m N, m E, deg yaw: a vehicle standing away from the mission's initial
COMPANION = 191  # our component id


def level_mission(tmp: Path, start: dict[str, Any] | None = None) -> Path:
    """The short mission with a level hold 1 m north: its first 5 s ask for no tilt."""
    path = short_mission(tmp)
    data = yaml.safe_load(path.read_text())
    data["name"] = "short_level"
    data["segments"][1]["hold"].update(position_m=[1.0, 0.0, -1.0], attitude_deg=[0, 0, 0])
    if start is not None:
        data["start"] = start
    path.write_text(yaml.safe_dump(data))
    return path


def sim(tmp: Path, mission: Path, *extra: str) -> tuple[subprocess.CompletedProcess, Path]:
    folder = tmp / "run"
    r = dualduct("sim", str(mission), "--log", str(folder), "--json", "--no-report", *extra,
                 timeout=180)
    return r, folder


def mission_start_ms(msgs: list[Any]) -> int:
    """time_boot_ms of mission time 0: our first control step's mark."""
    return next(m.time_boot_ms for m in msgs
                if m.get_type() == "NAMED_VALUE_FLOAT" and m.name == "q_norm")


def max_tilt_deg(msgs: list[Any], t0_ms: int, seconds: float) -> float:
    tilts = [math.degrees(math.acos(min(1.0, math.cos(m.roll) * math.cos(m.pitch))))
             for m in msgs if m.get_type() == "ATTITUDE"
             and t0_ms <= m.time_boot_ms <= t0_ms + seconds * 1000]
    assert len(tilts) > 100 * seconds
    return max(tilts)


@pytest.fixture(scope="module")
def offset_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("offset")
    r, folder = sim(tmp, level_mission(tmp), "--start-offset", *OFFSET)
    assert r.returncode in (0, 1), r.stderr[-2000:]
    return folder


def test_a_start_2_5_m_and_40_deg_away_takes_off_where_it_stands_and_passes(offset_run):
    summary = json.loads((offset_run / "summary.json").read_text())
    assert summary["passed"], summary["failures"]
    msgs = read_tlog(offset_run / "autopilot.tlog")
    t0 = mission_start_ms(msgs)
    assert max_tilt_deg(msgs, t0, 5.0) < 8.0
    # it took off from where it stood: 2.5 m north, and held 1 m north of that
    fc = [m for m in msgs if m.get_type() == "LOCAL_POSITION_NED"]
    first = next(m for m in fc if m.time_boot_ms >= t0)
    assert (first.x, first.y) == pytest.approx((2.5, 0.0), abs=0.02)
    hold = [m for m in fc if t0 + 4000 <= m.time_boot_ms <= t0 + 5000]
    assert all(abs(m.x - 3.5) < 0.05 and abs(m.y) < 0.05 for m in hold)
    # ... and turned to the mission's compass heading, north, during the take-off
    att = [m for m in msgs if m.get_type() == "ATTITUDE" and m.time_boot_ms >= t0]
    assert math.degrees(att[0].yaw) == pytest.approx(40.0, abs=1.0)
    assert all(abs(math.degrees(m.yaw)) < 1.0 for m in att
               if t0 + 2500 <= m.time_boot_ms <= t0 + 5000)
    assert any("mission flown from the start, 2.50 m N" in e for e in summary["events"])


def test_a_replay_of_the_offset_flight_places_the_mission_where_it_started(offset_run):
    r = dualduct("replay", str(offset_run / "autopilot.tlog"), "--json")
    assert r.returncode == 0, r.stderr
    c = json.loads(r.stdout)["commands"]
    assert c["match"] and c["compared"] > 1000 and c["max_abs_diff_wire"] <= 1e-9


def test_reference_and_debug_traffic_reaches_the_fc_at_2_hz_and_the_tlog_every_step(
        offset_run):
    """Messages per second the SITL received from the companion, by type."""
    def rates(path: Path) -> tuple[dict[str, float], float]:
        msgs = read_tlog(path)
        stamps = [m.time_boot_ms for m in msgs if m.get_type() == "ATTITUDE"]
        seconds = (max(stamps) - min(stamps)) / 1000.0
        ours = Counter(m.get_type() for m in msgs if m.get_srcComponent() == COMPANION)
        return {k: v / seconds for k, v in ours.items()}, seconds

    # our own tlog: every flying step's reference, estimate, position and state age (the 8 s
    # mission and the touchdown hold at 250 Hz)
    logged = Counter(m.get_type() if m.get_type() != "NAMED_VALUE_FLOAT" else m.name
                     for m in read_tlog(offset_run / "autopilot.tlog"))
    steps = logged["POSITION_TARGET_LOCAL_NED"]
    assert 8.0 * 250 < steps < 9.0 * 250
    assert logged["ATTITUDE_TARGET"] == logged["rho_hat"] == logged["q_norm"] == \
        logged["pos_age"] == logged["age_us"] == steps
    fc, seconds = rates(offset_run / "sitl.tlog")
    assert fc["SET_ACTUATOR_CONTROL_TARGET"] == pytest.approx(250.0, rel=0.02)
    flying = steps / 250.0 / seconds  # share of the run with the mission's controller
    for kind, per_step in (("POSITION_TARGET_LOCAL_NED", 1), ("ATTITUDE_TARGET", 1),
                           ("NAMED_VALUE_FLOAT", 4)):  # rho_hat, q_norm, pos_age, age_us
        assert fc[kind] == pytest.approx(2.0 * per_step * flying, abs=0.5 * per_step), kind
    # besides the commands: HEARTBEAT, a few COMMAND_LONG, the 2 Hz reference (was 41.5 /s)
    assert sum(v for k, v in fc.items() if k != "SET_ACTUATOR_CONTROL_TARGET") < 15.0



def test_two_offset_flights_with_one_seed_fly_the_same_states_and_commands(offset_run,
                                                                          tmp_path):
    """Lockstep determinism on the new pairing: the same states, stamps and commands."""
    r, again = sim(tmp_path, level_mission(tmp_path), "--start-offset", *OFFSET)
    assert r.returncode == 0, r.stderr[-2000:]

    def flown(folder: Path) -> list[tuple]:
        """Each state once and the answer that ticked it: a stamp seen before is a re-send,
        the answer to one, or the telemetry-loss trim the autopilot sends (stamped with the
        last state) when the SITL is slow for 0.3 s wall; how many follows the load."""
        out, seen = [], set()
        for m in read_tlog(folder / "autopilot.tlog"):
            kind = m.get_type()
            if kind in ("ATTITUDE", "LOCAL_POSITION_NED", "SET_ACTUATOR_CONTROL_TARGET"):
                stamp = (kind, m.time_usec if kind == "SET_ACTUATOR_CONTROL_TARGET"
                         else m.time_boot_ms)
                if stamp not in seen:
                    seen.add(stamp)
                    out.append((kind, *m.to_dict().values()))
        return out

    a, b = flown(offset_run), flown(again)
    assert len(a) > 4000 and a == b
    first = json.loads((offset_run / "summary.json").read_text())["metrics"]
    assert json.loads((again / "summary.json").read_text())["metrics"]["rms_position_m"] == \
        first["rms_position_m"]


def test_a_mission_pinned_to_absolute_coordinates_is_refused_naming_the_offset(tmp_path):
    mission = level_mission(tmp_path, {"frame": "absolute", "tolerance_m": 0.5,
                                       "tolerance_deg": 10})
    r, folder = sim(tmp_path, mission, "--start-offset", *OFFSET)
    assert r.returncode == 2, r.stderr[-2000:]
    summary = json.loads(r.stdout)
    assert summary["start_refused"] and not summary["passed"]
    assert summary["reason"].startswith("start is 2.50 m N, 0.00 m E, 0.00 m D and 40 deg "
                                        "yaw from the mission's initial pose")
    sent = [m for m in read_tlog(folder / "sitl.tlog") if m.get_type() == "COMMAND_LONG"]
    # SET_MESSAGE_INTERVAL and REQUEST_MESSAGE (AUTOPILOT_VERSION) only: no mode, no arm
    assert {m.command for m in sent} == {511, 512}
    # within its tolerance the same mission flies
    r, _ = sim(tmp_path / "near", mission, "--start-offset", "0.3", "0", "5")
    assert r.returncode == 0, r.stdout[-2000:]


def test_skewed_stamps_and_position_at_half_rate_fly_and_pass(tmp_path):
    """Position published 3 ms after the attitude and asked for at 125 Hz: the state is the
    latest attitude with the latest position, extrapolated (used to hang in 'setup')."""
    port = free_udp_port()
    sitl_log, run = tmp_path / "sitl", tmp_path / "run"
    sitl_log.mkdir()
    mission = short_mission(tmp_path)
    child = subprocess.Popen(
        [sys.executable, str(ROOT / "tests" / "skewed_sitl.py"), "--firmware", "skewed",
         "--mission", str(mission), "--companion", f"udpout:127.0.0.1:{port}", "--log",
         str(sitl_log), "--lockstep", "--exit-with-parent", "--quiet"],
        env=ENV, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        r = dualduct("fly", str(mission), "--connect", f"udpin:127.0.0.1:{port}",
                     "--position-rate", "125", "--log", str(run), "--json", "--no-report",
                     timeout=180)
    finally:
        stop(child)
    summary = json.loads(r.stdout)
    assert r.returncode == 0 and summary["passed"], summary.get("failures")
    assert summary["metrics"]["rms_position_m"] < 0.02
    msgs = read_tlog(run / "autopilot.tlog")
    positions = [m.time_boot_ms for m in msgs if m.get_type() == "LOCAL_POSITION_NED"]
    attitudes = [m.time_boot_ms for m in msgs if m.get_type() == "ATTITUDE"]
    assert len(positions) < 0.6 * len(attitudes)  # half the rate
    assert {p % 8 for p in positions[10:]} == {3}  # stamped 3 ms off the attitude's grid
    ages = [round(m.value * 1000) for m in msgs
            if m.get_type() == "NAMED_VALUE_FLOAT" and m.name == "pos_age"]
    assert set(ages) == {1, 5}  # each state's position age [ms], logged every step


@pytest.mark.parametrize("profile", ["px4-actuator-set", "ardupilot-rc-override",
                                     "ardupilot-lua"])
def test_each_profile_takes_off_where_it_stands_against_its_firmware(profile, tmp_path):
    """The start offset against each profile's own personality, with that firmware's stamps
    (px4-1.14: position 3 ms off the attitude at 100 Hz; ArduCopter: stamped at send time)."""
    setup = ["--defaults", str(ROOT / "firmware_params" / "ardupilot-rc-override.parm")] \
        if profile == "ardupilot-rc-override" else []
    r, folder = sim(tmp_path, level_mission(tmp_path), "--start-offset", *OFFSET,
                    "--output", profile, *setup)
    summary = json.loads(r.stdout)
    assert summary["passed"], (summary.get("failures"), r.stderr[-1000:])
    assert f"sitl ({PROFILE_CLASSES[profile].firmware})" in summary["sitl"]
    msgs = read_tlog(folder / "autopilot.tlog")
    assert max_tilt_deg(msgs, mission_start_ms(msgs), 5.0) < 8.0
