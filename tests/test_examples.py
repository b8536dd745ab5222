"""The scripts of examples/, each run as a user runs it (a separate process from the
repository root): each must print finite metrics within its mission's acceptance."""

from __future__ import annotations

import math
import re
import subprocess
import sys

import pytest
from processes import ENV, ROOT

from autopilot.mission.schema import load_mission

pytestmark = pytest.mark.process  # child processes (and, for the replay, the SITL's sockets)

ACCEPTANCE = load_mission(ROOT / "mission_files" / "pitch_hover_30.yaml").acceptance


def run_example(name: str, *args: str) -> str:
    r = subprocess.run([sys.executable, str(ROOT / "examples" / name), *args],
                       capture_output=True, text=True, timeout=300, env=ENV, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    return r.stdout


def values(out: str, key: str) -> list[float]:
    """Every ``key = number`` (or ``key = number,``) the output prints."""
    found = [float(v) for v in re.findall(rf"\b{key} = ([-+0-9.eEinfa]+)", out)]
    assert found, f"no {key} in:\n{out}"
    return found


def assert_tracks(out: str, count: int = 1) -> None:
    """``count`` flights' RMS errors printed, finite, positive and within the acceptance."""
    for key, limit in (("rms_position_m", ACCEPTANCE.rms_position_m),
                       ("rms_attitude_deg", ACCEPTANCE.rms_attitude_deg)):
        got = values(out, key)
        assert len(got) == count, out
        assert all(math.isfinite(v) and 0.0 < v <= limit for v in got), (key, got)


def test_fly_in_process_flies_the_shipped_mission_within_its_acceptance() -> None:
    out = run_example("fly_in_process.py")
    assert "pitch_hover_30: completed" in out and "passed" in out
    assert_tracks(out)
    assert 0.0 < values(out, "tilt_rate_rms_share")[0] <= ACCEPTANCE.tilt_rate_rms_share


def test_custom_law_flies_its_own_rejection_term() -> None:
    out = run_example("custom_law.py", "--ki", "0.5")
    assert "with law integral: completed, passed" in out
    assert_tracks(out)


def test_small_campaign_reads_one_row_per_draw() -> None:
    out = run_example("small_campaign.py", "--runs", "3", "--workers", "2")
    assert out.startswith("3 runs in ")
    assert sorted(re.findall(r"^run (\d) adaptive:", out, re.M)) == ["0", "1", "2"]
    assert_tracks(out, count=3)
    assert len(set(values(out, "rms_position_m"))) == 3  # three different draws flew


def test_replay_reproduces_the_commands_of_the_flight_it_flew() -> None:
    out = run_example("replay_log.py")
    assert "reference mission" in out
    assert values(out, "compared")[0] > 1000 and "match True" in out
    assert values(out, "max_abs_diff_wire")[0] <= 1e-9
    assert_tracks(out)
