"""``dualduct tune``: its cost, its gain blocks, and one small tuning end to end."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from processes import ROOT, dualduct

from autopilot.config import Section, load_yaml
from autopilot.control.laws import controller_config
from harness.campaign.tuning import KNOBS, block_for, cost, start_gains

LIMITS = {"rms_position_m": 0.02, "rms_attitude_deg": 1.0, "tilt_rate_rms_share": 0.25,
          "tilt_rate_p99_share": 1.0}


def row(pos: float = 0.01, att: float = 0.5, sat: float = 0.0, rms_share: float = 0.1,
        p99_share: float = 0.5, completed: bool = True) -> dict:
    return {"rms_position_m": pos, "rms_attitude_deg": att, "saturation_share": sat,
            "tilt_rate_rms_share": rms_share, "tilt_rate_p99_share": p99_share,
            "completed": completed, "passed": completed}


def test_the_cost_is_the_p90_errors_in_units_of_the_acceptance() -> None:
    rows = [row(pos=0.01 * (k + 1) / 10, att=0.1 * (k + 1)) for k in range(10)]
    expected = (np.percentile([0.001 * (k + 1) for k in range(10)], 90) / 0.02
                + np.percentile([0.1 * (k + 1) for k in range(10)], 90) / 1.0)
    assert cost(rows, LIMITS) == pytest.approx(expected)


def test_commands_the_servos_cannot_follow_and_failures_cost_more() -> None:
    base = cost([row()] * 10, LIMITS)
    assert cost([row(rms_share=0.5)] * 10, LIMITS) == pytest.approx(base + 4.0)
    assert cost([row(p99_share=2.0)] * 10, LIMITS) == pytest.approx(base + 4.0)
    assert cost([row(sat=0.1)] * 10, LIMITS) == pytest.approx(base + 1.0)
    crashed = [row()] * 9 + [row(pos=math.nan, att=math.nan, completed=False)]
    assert cost(crashed, LIMITS) > base + 2.0  # 20 x 10 % plus the far-off errors


@pytest.mark.parametrize("law", ["pid", "nominal"])
def test_a_block_scales_each_knob_and_is_a_valid_controller(law: str) -> None:
    mission = load_yaml(ROOT / "mission_files" / "pitch_hover_30.yaml")
    start = start_gains(law, mission)
    factors = np.array([2.0] + [1.0] * (len(KNOBS[law]) - 1))
    block = block_for(law, start, factors)
    first = KNOBS[law][0]
    got = block["pid"][first.key] if law == "pid" else block[first.key]
    for i, (a, b) in enumerate(zip(got, start[first.key], strict=True)):
        assert a == pytest.approx(2 * b if i in first.indices else b)
    config = controller_config(Section({**mission["controller"], **block}, "test"))
    assert config.law == law


@pytest.mark.process
def test_tune_writes_a_controller_block_a_mission_accepts(tmp_path: Path) -> None:
    out = tmp_path / "tune"
    res = dualduct("tune", "mission_files/pitch_hover_30.yaml", "--law", "nominal", "--runs",
                   "1", "--budget", "3", "--workers", "1", "--out", str(out), "--json")
    assert res.returncode == 0, res.stderr
    block = yaml.safe_load((out / "controller.yaml").read_text())
    assert block["law"] == "nominal" and len(block["L1"]) == 6
    history = (out / "history.csv").read_text().splitlines()
    assert len(history) == 4  # header + the three evaluations of the budget
    assert "--law nominal" in (out / "controller.yaml").read_text()  # how it was made


def test_tune_refuses_an_unknown_law() -> None:
    from autopilot.cli import main

    assert main(["tune", str(ROOT / "mission_files" / "pitch_hover_30.yaml"), "--law", "lqr"]) == 2
