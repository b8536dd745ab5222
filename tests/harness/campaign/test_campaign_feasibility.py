"""Feasibility per draw: the margined trim check along a mission's reference, the
campaign rows' trim columns, the summary over feasible draws, and results tables written
before the columns existed."""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from pathlib import Path

import pytest
import yaml
from processes import ROOT, short_mission

from autopilot.control.trim import THRUST_SHARE, TILT_MARGIN_DEG, hover_trim, margin
from autopilot.mission.feasibility import mission_feasibility
from autopilot.mission.schema import load_mission, mission_from_dict
from autopilot.vehicle.airframe import load_airframe
from harness.campaign import run_campaign
from harness.campaign.sampling import draw_run
from harness.campaign.single_run import TRIM, columns, draw_trim, fly_run
from harness.campaign.spec import campaign_from_dict
from harness.campaign.summary import law_summary, summarize, trim_summary
from harness.campaign.table import TableWriter, read_table, table_columns

LIMITS = {"rms_position_m": 0.02, "rms_attitude_deg": 1.0, "max_position_m": math.inf}


def _mission():
    return load_mission(ROOT / "mission_files" / "pitch_hover_30.yaml")


def test_the_margins_are_the_stated_ones():
    af = load_airframe("default")
    level = hover_trim(af, 0.0, 0.0).command
    m = margin(level, af)
    assert m.actuator in ("T1", "T2") and m.limit == pytest.approx(THRUST_SHARE * 60.0)
    assert m.ratio == pytest.approx(af.weight / 2 / (THRUST_SHARE * 60.0))
    tilted = dataclasses.replace(level, beta=(math.radians(55.0), math.radians(-20.0)))
    m = margin(tilted, af)
    assert (m.actuator, m.limit) == ("beta1", pytest.approx(60.0 - TILT_MARGIN_DEG))
    assert m.ratio == pytest.approx(55.0 / 50.0) and m.text() == "beta1 55.0 deg of 50 deg"
    assert margin(tilted, af, tilt_margin_deg=0.0, thrust_share=1.0).ratio == \
        pytest.approx(55.0 / 60.0)


def test_a_centre_of_mass_far_aft_is_infeasible_and_names_the_lateral_tilt():
    mission = _mission()
    nominal = mission_feasibility(mission, load_airframe("default"))
    assert nominal.feasible and nominal.ratio < 0.7
    # 3 cm aft: level hover needs 2 c T sin(beta) = s m g, beta about 56 deg of 60
    aft = dataclasses.replace(load_airframe("default"), s=0.03)
    f = mission_feasibility(mission, aft)
    assert not f.feasible and f.ratio > 1.1
    assert f.binding.actuator.startswith("beta") and abs(f.binding.need) > 55.0
    assert f.text().startswith(f.binding.actuator) and " at " in f.text()
    at_zero = mission_feasibility(mission, aft, tilt_margin_deg=0.0, thrust_share=1.0)
    assert at_zero.feasible  # inside the ranges, inside no margin
    far = dataclasses.replace(aft, s=0.06)
    assert not mission_feasibility(mission, far, tilt_margin_deg=0.0, thrust_share=1.0).feasible


def test_the_reference_acceleration_counts(tmp_path):
    data = yaml.safe_load(short_mission(tmp_path).read_text())
    # peak acceleration 5.77 x 2 m / (1.2 s)^2 = 8 m/s^2 up, then as much down (less than g)
    data["segments"][0] = {"takeoff": {"altitude_m": 2.0, "duration_s": 1.2}}
    mission = mission_from_dict(data, "fast_takeoff.yaml")
    af = load_airframe("default")
    assert mission_feasibility(mission, af, dynamic=False).feasible
    f = mission_feasibility(mission, af)
    assert not f.feasible and f.binding.actuator.startswith("T") and f.segment == "takeoff"
    assert f.binding.need == pytest.approx(af.weight / 2 * (1 + 8.0 / af.gravity), rel=0.02)


def test_the_helix_is_checked_along_its_path():
    data = yaml.safe_load((ROOT / "mission_files" / "helix.yaml").read_text())
    for seg in data["segments"]:
        if "helix" in seg:
            seg["helix"]["rate_rad_s"] = 4.0  # 16 m/s^2 toward the axis on a 1 m radius
    mission = mission_from_dict(data, "fast_helix.yaml")
    af = load_airframe("default")
    assert mission_feasibility(mission, af, dynamic=False).feasible  # its attitude alone
    f = mission_feasibility(mission, af)
    assert not f.feasible and f.segment == "helix"  # the lateral tilt that turns it binds


SPEC = {"name": "t", "mission": "short_hover.yaml", "runs": 2, "seed": 5,
        "laws": {"adaptive": {}}, "parameters": {"mass_scale": {"uniform": [0.95, 1.05]}}}


def _spec(tmp_path: Path, seed: int = 5, **parameters: dict):
    short_mission(tmp_path)
    data = copy.deepcopy(SPEC)
    data["seed"] = seed
    data["parameters"].update(parameters)
    return campaign_from_dict(data, str(tmp_path / "spec.yaml"), tmp_path)


def test_a_run_row_carries_the_trim_columns(tmp_path):
    spec = _spec(tmp_path)
    assert set(TRIM) <= set(columns(spec))
    row = fly_run(spec, 0, "adaptive")
    assert row["trim_feasible"] is True and 0.0 < row["trim_margin"] <= 1.0
    assert row["trim_limit"].startswith("T") and row["completed"]
    aft = _spec(tmp_path, com_s_m={"value": 0.03})
    trim = draw_trim(aft, 0)
    assert trim["trim_feasible"] is False and trim["trim_margin"] > 1.0
    assert " at takeoff, " in trim["trim_limit"]  # its 2 s climb: thrust with the lateral tilt


def _row(index: int, law: str, passed: bool, feasible: bool | None, **extra: object) -> dict:
    return {"index": index, "law": law, "passed": passed, "completed": True, "samples": 10,
            "rms_position_m": 0.01, "rms_attitude_deg": 0.5, "max_position_m": 0.02,
            "reason": "passed" if passed else "rms_attitude_deg 5 > 1",
            "trim_feasible": feasible, "trim_margin": 1.2 if feasible is False else 0.8,
            "trim_limit": "beta1 60.0 deg of 50 deg at takeoff, t 1.0 s, roll/pitch 0.0/0.0 deg"
            if feasible is False else "T1 30.0 N of 54 N at hold, t 9.0 s, roll/pitch 0/30 deg",
            **extra}


def test_the_feasible_pass_rate_counts_only_feasible_draws():
    rows = [_row(i, "a", passed=i < 6, feasible=i < 6) for i in range(10)]
    rows += [_row(10, "a", passed=False, feasible=None),
             _row(11, "a", passed=False, feasible=True,
                  reason="loss of control: error 66 deg; no scored samples")]
    s = law_summary(rows, [], LIMITS)
    assert (s["passed"], s["runs"]) == (6, 12)
    f = s["trim_feasible"]
    assert (f["passed"], f["runs"], f["pass_rate"]) == (6, 7, pytest.approx(6 / 7))
    assert f["pass_rate_ci95"][0] < 6 / 7 < f["pass_rate_ci95"][1] <= 1.0
    assert (s["trim_infeasible"], s["trim_unknown"], s["trim_infeasible_passed"]) == (4, 1, 0)
    assert s["loss_of_control_feasible"] == [11]
    t = trim_summary(rows + [_row(6, "b", passed=True, feasible=False)])
    assert (t["draws"], t["feasible"], t["infeasible"], t["unknown"]) == (12, 7, 4, 1)
    assert [d["index"] for d in t["infeasible_draws"]] == [6, 7, 8, 9]
    assert t["infeasible_by_limit"] == {"beta at takeoff": [6, 7, 8, 9]}
    assert t["margins"]["tilt_margin_deg"] == TILT_MARGIN_DEG


def _old_table(path: Path, spec, passed: bool) -> list[str]:
    """A results.csv of every run of ``spec`` as written before the trim columns."""
    old = [c for c in columns(spec) if c not in TRIM]
    writer = TableWriter(path, old)
    for i in range(spec.runs):
        plant_seed, draw = draw_run(spec, i)
        row = {k: math.nan for k in old}
        row.update({k: v for k, v in _row(i, "adaptive", passed, None).items() if k in old},
                   plant_seed=plant_seed, **draw, sim_time_s=10.0, wall_time_s=1.0)
        writer.write(row)
    writer.close()
    return old


def test_a_results_table_without_the_trim_columns_still_summarises(tmp_path):
    spec = _spec(tmp_path)
    path = tmp_path / "results.csv"
    _old_table(path, spec, passed=True)
    rows = read_table(path)
    assert rows and "trim_feasible" not in rows[0]
    s = summarize(rows, spec.law_names, spec.varied, LIMITS)
    law = s["laws"]["adaptive"]
    assert law["passed"] == spec.runs and law["trim_unknown"] == spec.runs
    assert law["trim_feasible"]["runs"] == 0 and s["trim"]["unknown"] == spec.runs


def test_resuming_a_table_without_the_trim_columns_recomputes_them(tmp_path):
    spec = _spec(tmp_path, seed=10, com_s_m={"choice": [0.0, 0.03]})  # draws 0.03, 0.0
    folder = tmp_path / "campaign"
    folder.mkdir()
    old = _old_table(folder / "results.csv", spec, passed=False)
    result = run_campaign(spec, folder, workers=1, make_plots=False)
    assert result.flown == 0  # every run was in the table: nothing flown again
    assert table_columns(folder / "results.csv") == columns(spec) != old
    rows = read_table(folder / "results.csv")
    assert [(r["com_s_m"], r["trim_feasible"]) for r in rows] == [(0.03, False), (0.0, True)]
    assert rows[0]["trim_limit"].startswith("beta") and rows[0]["trim_margin"] > 1.0
    assert json.loads((folder / "campaign.json").read_text())["trim_check"]["thrust_share"] \
        == THRUST_SHARE
    assert result.summary["trim"]["unknown"] == 0
