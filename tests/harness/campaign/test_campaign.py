"""Campaigns in process: the spec's validation, reproducible draws that perturb the plant only,
the in-process flight against its own rules, the results table and the summary's statistics."""

from __future__ import annotations

import math
import struct
from pathlib import Path

import pytest
import yaml
from processes import ROOT, short_mission

from autopilot.config import ConfigError
from autopilot.types import VehicleState
from harness.campaign import load_campaign
from harness.campaign.sampling import draw_run, run_documents
from harness.campaign.single_run import fly_documents, fly_run
from harness.campaign.spec import campaign_from_dict
from harness.campaign.summary import acceptance_ratio, influence, paired, wilson_interval
from harness.campaign.table import TableWriter, read_table
from harness.inprocess import wire_state

SPEC = {"name": "t", "mission": "short_hover.yaml", "runs": 6, "seed": 5,
        "laws": {"adaptive": {}, "nominal": {"law": "nominal"}},
        "parameters": {"mass_scale": {"uniform": [0.9, 1.1]},
                       "com_s_m": {"normal": [0.0, 0.01]},
                       "sensor_latency_s": {"choice": [0.0, 0.004]},
                       "gust_m_s": {"uniform": [0.0, 2.0]},
                       "gust_start_s": {"value": 3.0},
                       "initial_yaw_deg": {"uniform": [-5.0, 5.0]}}}


def _spec(tmp_path: Path, **changes: object):
    short_mission(tmp_path)
    return campaign_from_dict({**SPEC, **changes}, str(tmp_path / "spec.yaml"), tmp_path)


def test_the_shipped_spec_validates():
    spec = load_campaign(ROOT / "campaigns" / "pitch_hover_30.yaml")
    assert spec.law_names == ["adaptive", "nominal"] and spec.runs == 200
    assert {"mass_scale", "com_s_m", "k_t_scale", "gust_m_s", "sensor_latency_s"} <= \
        set(spec.varied)


@pytest.mark.parametrize("changes, field", [
    ({"parameters": {"mass": {"uniform": [0.9, 1.1]}}}, "parameters.mass"),
    ({"parameters": {"mass_scale": {"uniform": [1.1, 0.9]}}}, "parameters.mass_scale.uniform"),
    ({"parameters": {"mass_scale": {"uniform": [0.0, 1.1]}}}, "parameters.mass_scale.uniform[0]"),
    ({"parameters": {"mass_scale": {"uniform": [0.9, 1.1], "value": 1}}},
     "parameters.mass_scale"),
    ({"parameters": {"com_s_m": {"normal": [0.0, -1.0]}}}, "parameters.com_s_m.normal"),
    ({"laws": {"robust": {"law": "robus"}}}, "laws.robust.law"),
    ({"laws": {"fast": {"L1": [1, 2]}}}, "laws.fast.L1"),
    ({"laws": {}}, "laws"),
    ({"runs": 0}, "runs"),
    ({"mission": "nowhere.yaml"}, "mission"),
    ({"extra": 1}, "extra"),
])
def test_a_bad_spec_names_the_field(tmp_path, changes, field):
    with pytest.raises(ConfigError) as err:
        _spec(tmp_path, **changes)
    assert err.value.field == field, err.value


def test_wind_parameters_need_the_wind_effect(tmp_path):
    path = short_mission(tmp_path)
    data = yaml.safe_load(path.read_text())
    data["sim"]["effects"]["wind"] = False
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="sim.effects.wind is off"):
        campaign_from_dict(SPEC, str(tmp_path / "spec.yaml"), tmp_path)


def test_a_run_is_drawn_from_the_seed_and_its_index_alone(tmp_path):
    spec = _spec(tmp_path)
    backwards = [draw_run(spec, i) for i in reversed(range(spec.runs))][::-1]
    assert [draw_run(spec, i) for i in range(spec.runs)] == backwards
    assert len({d[1]["mass_scale"] for d in backwards}) == spec.runs
    other = _spec(tmp_path, seed=6)
    assert draw_run(other, 0) != draw_run(spec, 0)
    assert all(d[1]["gust_start_s"] == 3.0 and d[1]["sensor_latency_s"] in (0.0, 0.004)
               for d in backwards)


def test_the_draw_perturbs_the_plant_and_the_controller_keeps_its_model(tmp_path):
    spec = _spec(tmp_path)
    docs = run_documents(spec, 2, "nominal")
    nominal = yaml.safe_load((ROOT / "autopilot/vehicle/airframes/default.yaml").read_text())
    assert docs.airframe["mass_kg"] == pytest.approx(nominal["mass_kg"] * docs.draw["mass_scale"])
    assert docs.airframe["geometry_m"]["s"] == pytest.approx(docs.draw["com_s_m"])
    assert docs.mission["airframe"] == "default"  # the controller's: nominal, packaged
    assert docs.mission["controller"]["law"] == "nominal"
    assert docs.mission["controller"]["L1"] == spec.mission_data["controller"]["L1"]
    gust = docs.mission["sim"]["wind"]["gusts"][-1]
    assert gust["start_s"] == 3.0 and math.hypot(*gust["amplitude_m_s"][:2]) == \
        pytest.approx(docs.draw["gust_m_s"])
    assert docs.mission["sim"]["sensors"]["latency_s"] == docs.draw["sensor_latency_s"]
    assert docs.mission["initial"]["attitude_deg"][2] == pytest.approx(
        docs.draw["initial_yaw_deg"])
    assert docs.mission["sim"]["seed"] == docs.plant_seed == run_documents(spec, 2,
                                                                           "adaptive").plant_seed
    assert "seed" not in spec.mission_data["sim"]  # the spec itself is untouched


@pytest.mark.slow
def test_a_run_flies_in_process_and_repeats_exactly(tmp_path):
    spec = _spec(tmp_path)
    a, b = fly_run(spec, 1, "adaptive"), fly_run(spec, 1, "adaptive")
    assert a["completed"] and a["samples"] > 100
    keys = ("rms_position_m", "max_position_m", "rms_attitude_deg", "final_rho_hat")
    assert [a[k] for k in keys] == [b[k] for k in keys]
    c = fly_run(spec, 2, "adaptive")
    assert c["rms_position_m"] != a["rms_position_m"]


@pytest.mark.slow
def test_a_draw_past_the_pitch_authority_still_lands_on_its_gear_and_disarms():
    # run 5 of the shipped campaign: the centre of mass 2.7 cm aft and 2.1 cm low; the vehicle
    # hovers pitched -7 deg, and on a plant without landing gear it stayed so on the ground,
    # thrust above the weight, until "no touchdown and disarm in time"
    spec = load_campaign(ROOT / "campaigns" / "pitch_hover_30_laws.yaml")
    row = fly_run(spec, 5, "adaptive")
    assert row["com_s_m"] < -0.02 and row["com_h_m"] > 0.02
    assert row["completed"] and "no touchdown" not in row["reason"]


def test_an_impossible_draw_is_a_failed_row_not_a_crash(tmp_path):
    spec = _spec(tmp_path)
    docs = run_documents(spec, 0, "adaptive")
    docs.airframe["fan"]["drag_torque_ratio_m"] = -1.0  # what no airframe file may hold
    row = fly_documents(docs, "t")
    assert not row["passed"] and row["reason"].startswith("invalid draw")
    assert math.isnan(row["rms_position_m"])


def test_the_wire_rounds_the_state_to_float32_and_drops_non_finite():
    s = VehicleState(0.1, (0.1, 0.2, -1.3), (0.01, 0.0, 0.0), (0.3, 0.1, 0.2), (0.0, 0.0, 0.1))
    w = wire_state(s, 1234)
    assert w is not None and w.t == 1.234
    assert w.position[0] == struct.unpack("<f", struct.pack("<f", 0.1))[0] != 0.1
    assert wire_state(VehicleState(0.1, (math.nan, 0, 0), s.velocity, s.attitude, s.rates),
                      1) is None
    assert wire_state(VehicleState(0.1, (1e39, 0, 0), s.velocity, s.attitude, s.rates),
                      1) is None


def test_the_table_round_trips_and_drops_a_cut_last_line(tmp_path):
    path = tmp_path / "results.csv"
    writer = TableWriter(path, ["index", "law", "x", "passed", "reason"])
    writer.write({"index": 0, "law": "a", "x": 0.1 + 0.2, "passed": True, "reason": "passed"})
    writer.write({"index": 1, "law": "a", "x": math.nan, "passed": False, "reason": "a; b"})
    writer.close()
    with path.open("a") as f:
        f.write("2,a,0.5")  # the row being written when the campaign was stopped
    rows = read_table(path)
    assert [r["index"] for r in rows] == [0, 1]
    assert rows[0]["x"] == 0.1 + 0.2 and rows[0]["passed"] is True
    assert math.isnan(rows[1]["x"]) and rows[1]["reason"] == "a; b"
    assert path.read_text().endswith("\n")


def test_wilson_interval_matches_known_values():
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    lo, hi = wilson_interval(50, 100)
    assert (lo, hi) == pytest.approx((0.4038, 0.5962), abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)


LIMITS = {"rms_position_m": 0.02, "rms_attitude_deg": 1.0, "max_position_m": math.inf}


def test_the_acceptance_ratio_is_the_worst_metric_over_its_limit():
    row = {"rms_position_m": 0.001, "rms_attitude_deg": 1.5, "max_position_m": 1.0,
           "samples": 10}
    assert acceptance_ratio(row, LIMITS) == pytest.approx(1.5)
    assert acceptance_ratio({**row, "rms_position_m": math.nan}, LIMITS) == math.inf


def test_influence_sees_a_parameter_whose_pass_rate_peaks_inside_its_range():
    x = [i / 79 * 2 - 1 for i in range(80)]  # -1..1
    rows = [{"p": v, "q": float((i * 7) % 5), "passed": abs(v) < 0.3} for i, v in enumerate(x)]
    ranked = influence(rows, ["q", "p"])
    assert list(ranked) == ["p", "q"] and ranked["p"] == 1.0 and ranked["q"] < 0.5


def test_paired_comparison_counts_who_wins_each_draw():
    rows = [{"index": i, "law": law, "rms_position_m": e}
            for i in range(4) for law, e in (("a", 0.01 * i), ("b", 0.02))]
    (p,) = paired(rows, ["a", "b"])
    assert p["runs"] == 4 and p["a_better_share"] == 0.5
    assert p["median_difference_m"] == pytest.approx(-0.005)
