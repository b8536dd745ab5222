"""No input makes the autopilot unsafe or silent, in-process: bad flags, missions, log and
output paths, foreign bytes and error series that need no flight, plus a Hypothesis test over
generated missions.

Flags are parsed by the real ``dualduct`` parser, missions loaded by the real schema, the
loss-of-control watch fed synthetic error series. The rows that need a flight controller
(SITL start-up errors, a refused arm, the abort over MAVLink, replays of a flown log) are in
``tests/test_inputs_flight.py``.
"""

from __future__ import annotations

import copy
import math
import threading
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from missions import MISSIONS
from processes import ROOT
from property_budget import examples

from autopilot.cli import build_parser, main
from autopilot.config import MAX_FILE_BYTES, ConfigError, load_yaml
from autopilot.flight.abort import AbortConfig, LossOfControl
from autopilot.flight.run import run_folder
from autopilot.mission.schema import (
    IMPLICIT_LAND_S,
    MAX_GAIN_STEP,
    MAX_POSES,
    MAX_SEGMENT_S,
    SINGULARITY_MARGIN_DEG,
    load_mission,
    mission_from_dict,
)

HOVER_30 = ROOT / "mission_files" / "pitch_hover_30.yaml"
BASE = yaml.safe_load(HOVER_30.read_text())


def _mission(**changes: object) -> dict:
    data = copy.deepcopy(BASE)
    data.update(changes)
    return data


def _refusal(data: dict) -> ConfigError:
    with pytest.raises(ConfigError) as err:
        mission_from_dict(data, "m.yaml")
    return err.value


# -- flags -----------------------------------------------------------------------------------

@pytest.mark.parametrize("value", ["nan", "-1", "0", "inf", "1e308"])
def test_the_telemetry_timeout_cannot_switch_the_failsafe_off(value, capsys):
    for command in ("sim", "fly"):
        with pytest.raises(SystemExit) as stop:
            build_parser().parse_args([command, str(HOVER_30), "--telemetry-timeout", value])
        assert stop.value.code == 2
        assert "argument --telemetry-timeout" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [
    ["fly", str(HOVER_30), "--system-id", "0"],
    ["fly", str(HOVER_30), "--system-id", "nan"],
    ["replay", "x.tlog", "--speed", "nan"],
    ["replay", "x.tlog", "--speed", "0"],
    ["reproduce", "--duration", "inf"],
    ["trim", "--attitude", "0", "nan", "0"],
    ["trim", "--attitude", "0", "1e308", "0"],
    ["sim", str(HOVER_30), "--blackout", "nan:1"],
    ["proxy", "--listen", "127.0.0.1:1", "--to", "127.0.0.1:2", "--duration", "nan"],
])
def test_numeric_flags_are_finite_and_in_range(argv, capsys):
    with pytest.raises(SystemExit) as stop:
        build_parser().parse_args(argv)
    assert stop.value.code == 2
    flag = [a for a in argv if a.startswith("--")][-1]
    assert f"argument {flag}" in capsys.readouterr().err


def test_the_sitl_flags_are_validated_too(capsys):
    from sitl.cli import build_parser as sitl_parser
    from sitl.flight_controller.failsafe_config import FailsafeConfig

    for flag in ("--offboard-loss-timeout", "--lockstep-timeout", "--max-arm-tilt",
                 "--duration"):
        with pytest.raises(SystemExit) as stop:
            sitl_parser().parse_args([flag, "nan"])
        assert stop.value.code == 2
        assert f"argument {flag}" in capsys.readouterr().err
    with pytest.raises(ValueError, match="offboard_loss_timeout_s must be <= 10"):
        FailsafeConfig(offboard_loss_timeout_s=1e308)  # the mission's sim.failsafe block


# -- mission limits --------------------------------------------------------------------------

@pytest.mark.parametrize("pitch", [89.9, 90.0, -90.0, 80.1])
def test_a_hold_near_the_euler_singularity_is_refused(pitch):
    data = _mission(segments=[{"takeoff": {"altitude_m": 2.0, "duration_s": 6.0}},
                              {"hold": {"attitude_deg": [0, pitch, 0], "duration_s": 5.0}}])
    err = _refusal(data)
    assert err.field == "segments[1].hold.attitude_deg" and "singularity" in err.message


def test_an_initial_pitch_near_the_singularity_is_refused():
    err = _refusal(_mission(initial={"attitude_deg": [0, 89.9, 0]}))
    assert err.field == "initial.attitude_deg" and "singularity" in err.message


def test_75_and_80_degrees_still_load():
    for pitch in (75.0, 90.0 - SINGULARITY_MARGIN_DEG):
        data = _mission(segments=[{"takeoff": {"altitude_m": 2.0, "duration_s": 6.0}},
                                  {"hold": {"attitude_deg": [0, pitch, 0], "duration_s": 5.0}}])
        # 16 s of segments, then the landing every mission ends with: levelling (5 s by
        # default) and the descent
        assert mission_from_dict(data, "m.yaml").duration == pytest.approx(
            16.0 + 5.0 + IMPLICIT_LAND_S)


def test_a_mission_that_does_not_end_in_a_landing_gets_one():
    data = _mission(segments=[{"hold": {"duration_s": 0.5}}])
    mission = mission_from_dict(data, "m.yaml")
    assert mission.segment_kinds[0] == "hold" and mission.segment_kinds[-1] == "land"
    end = mission.trajectory.update(mission.duration)
    # aims below the ground it stands on, so touchdown comes with thrust below the weight
    assert end.position[2] > mission.initial.position[2] and end.near_ground
    landed = _mission(segments=[{"hold": {"duration_s": 0.5}}, {"land": {"duration_s": 2.0}}])
    assert mission_from_dict(landed, "m.yaml").segment_kinds.count("land") == 1


def test_every_shipped_mission_still_loads():
    for path in sorted((ROOT / "mission_files").iterdir()):
        if path.suffix in (".yaml", ".plan", ".waypoints"):
            assert load_mission(path).duration > 10.0


def test_an_infeasible_attitude_inside_a_transition_is_refused():
    """Upside down at pitch -80 and at +80 the default airframe hovers (tilts beyond 90 deg),
    at pitch -60 on the way from one to the other it cannot: checking the poses is not enough."""
    start = {"position_m": [0, 0, -2], "attitude_deg": [-180, -80, 0]}
    flip = {"hold": {"attitude_deg": [-180, 80, 0], "duration_s": 1.0}}
    err = _refusal(_mission(initial=start, segments=[flip]))
    assert err.field == "segments[0].hold.attitude_deg" and "on the way there" in err.message
    for pitch in (-80, 80):  # each end alone is feasible
        start["attitude_deg"] = flip["hold"]["attitude_deg"] = [-180, pitch, 0]
        mission_from_dict(_mission(initial=start, segments=[flip]), "m.yaml")


@pytest.mark.parametrize("segment,field", [
    ({"hold": {"duration_s": 1e308}}, "segments[0].hold.duration_s"),
    ({"hold": {"transition_s": MAX_SEGMENT_S + 1, "duration_s": 1}},
     "segments[0].hold.transition_s"),
    ({"takeoff": {"altitude_m": 1, "duration_s": 1e9}}, "segments[0].takeoff.duration_s"),
])
def test_durations_beyond_the_cap_are_refused(segment, field):
    assert _refusal(_mission(segments=[segment])).field == field


def test_a_mission_longer_than_the_cap_is_refused():
    hold = {"hold": {"duration_s": MAX_SEGMENT_S}}
    assert _refusal(_mission(segments=[hold] * 3)).field == "segments"


@pytest.mark.parametrize("gains", ["L1", "L2"])
def test_gains_beyond_the_discrete_stability_bound_are_refused(gains):
    controller = dict(BASE["controller"], **{gains: 1e308})
    err = _refusal(_mission(controller=controller))
    assert err.field == f"controller.{gains}" and "above" in err.message
    rate = BASE["controller"]["rate_hz"]
    controller[gains] = MAX_GAIN_STEP * rate  # exactly at the bound: accepted
    mission_from_dict(_mission(controller=controller), "m.yaml")


def test_too_many_segments_or_waypoints_are_refused():
    hold = {"hold": {"duration_s": 0.1}}
    assert _refusal(_mission(segments=[hold] * (MAX_POSES + 1))).field == "segments"
    points = [{"position_m": [0, 0, -1]}] * MAX_POSES
    err = _refusal(_mission(segments=[hold, {"waypoints": {"points": points}}]))
    assert err.field == "segments[1].waypoints.points"


def test_duplicate_yaml_keys_are_refused(tmp_path):
    path = tmp_path / "dup.yaml"
    path.write_text("name: dup\nsegments:\n  - takeoff: {altitude_m: 2, duration_s: 6,\n"
                    "                duration_s: 99}\n")
    with pytest.raises(ConfigError, match=r"line 4: invalid YAML: duplicate key 'duration_s' "
                                          r"\(first on line 3\)"):
        load_mission(path)
    path.write_text("name: a\nname: b\nsegments: [{hold: {duration_s: 1}}]\n")
    with pytest.raises(ConfigError, match="duplicate key 'name'"):
        load_yaml(path)


def test_a_huge_mission_file_is_refused_before_it_is_read(tmp_path):
    path = tmp_path / "huge.yaml"
    with open(path, "wb") as f:
        f.write(HOVER_30.read_bytes())
        f.truncate(50_000_000)  # 50 MB, sparse: the refusal reads at most the cap
    with pytest.raises(ConfigError, match=f"larger than {MAX_FILE_BYTES} bytes"):
        load_mission(path)
    plan = tmp_path / "huge.plan"
    plan.write_bytes(b" " * (MAX_FILE_BYTES + 1))
    with pytest.raises(ConfigError, match="larger than"):
        load_mission(plan)


# -- run folders, --log and --out ------------------------------------------------------------

def test_runs_started_in_the_same_second_get_their_own_folders(tmp_path, monkeypatch):
    import autopilot.flight.run as run

    monkeypatch.setattr(run.time, "strftime", lambda _fmt: "20261215-065000")
    mission = load_mission(HOVER_30)
    folders: list[Path] = []
    lock = threading.Lock()

    def start() -> None:
        folder = run_folder(mission, None, tmp_path / "runs")
        with lock:
            folders.append(folder)

    threads = [threading.Thread(target=start) for _ in range(16)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(set(folders)) == 16
    assert tmp_path / "runs" / "pitch_hover_30-20261215-065000" in folders
    assert tmp_path / "runs" / "pitch_hover_30-20261215-065000-16" in folders


def test_a_log_folder_that_holds_a_run_is_refused(tmp_path):
    (tmp_path / "summary.json").write_text("{}")
    with pytest.raises(ConfigError, match="already holds a run"):
        run_folder(load_mission(HOVER_30), str(tmp_path))


@pytest.mark.parametrize("argv", [
    ["sim", str(HOVER_30), "--log", "{file}"],
    ["fly", str(HOVER_30), "--log", "{file}/below"],
    ["report", "{file}", "--out", "{file}"],
    ["reproduce", "--missions", "hover30", "--laws", "nominal", "--out", "{file}"],
])
def test_bad_log_and_out_paths_exit_2_with_a_message(argv, tmp_path, capsys):
    existing = tmp_path / "a_file"
    existing.write_text("not a folder")
    code = main([a.replace("{file}", str(existing)) for a in argv])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert ("--log" if "--log" in argv else "--out") in err


# -- trim ------------------------------------------------------------------------------------

def test_trim_exits_1_when_infeasible(capsys):
    assert main(["trim", "--airframe", "thesis_table", "--attitude", "0", "30", "0"]) == 1
    assert "feasible: NO" in capsys.readouterr().out
    assert main(["trim", "--attitude", "0", "30", "0", "--json"]) == 0


def test_trim_refuses_a_pitch_beyond_90(capsys):
    assert main(["trim", "--attitude", "0", "103", "0"]) == 2
    assert "--attitude: pitch must lie within -90..90" in capsys.readouterr().err


# -- logs ------------------------------------------------------------------------------------

def test_random_bytes_named_bin_give_one_line(tmp_path, capfd):
    import random

    path = tmp_path / "random.bin"
    path.write_bytes(random.Random(14).randbytes(200_000))
    assert main(["report", str(path)]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1, err[:3]
    assert "bad headers or unknown message types" in err[0] and "dualduct:" in err[0]


# -- the loss-of-control watch ---------------------------------------------------------------

def _steps(watch: LossOfControl, att_deg: float, pos_m: float, saturated: bool, t0: float,
           seconds: float) -> tuple[str | None, float]:
    t = t0
    while t < t0 + seconds:
        why = watch.update(t, (math.radians(att_deg), 0, 0, pos_m, 0, 0), saturated)
        if why is not None:
            return why, t
        t = round(t + 0.004, 6)
    return None, t


def test_the_watch_aborts_after_the_error_bound_holds_for_its_time():
    watch = LossOfControl(AbortConfig())
    assert _steps(watch, 29.0, 1.9, False, 0.0, 5.0)[0] is None  # inside the bounds
    why, t = _steps(watch, 31.0, 0.0, False, 5.0, 2.0)
    assert why is not None and "since t = 5.00 s" in why and t == pytest.approx(5.5)
    why, t = _steps(LossOfControl(AbortConfig()), 0.0, 2.1, False, 0.0, 2.0)
    assert why is not None and t == pytest.approx(0.5)
    why, _ = _steps(LossOfControl(AbortConfig()), math.nan, 0.0, False, 0.0, 2.0)
    assert why is not None  # NaN counts as beyond


def test_a_short_excursion_does_not_abort():
    watch = LossOfControl(AbortConfig())
    for start in (0.0, 1.0, 2.0):
        assert _steps(watch, 45.0, 3.0, False, start, 0.4)[0] is None
        assert _steps(watch, 1.0, 0.0, False, start + 0.4, 0.6)[0] is None


def test_continuous_saturation_aborts_and_can_be_disabled_only_explicitly():
    why, t = _steps(LossOfControl(AbortConfig()), 0.0, 0.0, True, 0.0, 5.0)
    assert why is not None and "saturated" in why and t == pytest.approx(2.0)
    assert _steps(LossOfControl(AbortConfig(enabled=False)), 90.0, 9.0, True, 0, 5)[0] is None
    mission = mission_from_dict(_mission(abort={"enabled": False}), "m.yaml")
    assert mission.abort.enabled is False
    assert mission_from_dict(_mission(), "m.yaml").abort == AbortConfig()
    err = _refusal(_mission(abort={"attitude_error_deg": math.nan}))
    assert err.field == "abort.attitude_error_deg"
    assert _refusal(_mission(abort={"action": "pray"})).field == "abort.action"


# -- generated missions ----------------------------------------------------------------------



@settings(max_examples=examples(300), deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(MISSIONS)
def test_a_generated_mission_loads_or_is_refused_naming_a_field(data):
    try:
        mission = mission_from_dict(data, "generated.yaml")
    except ConfigError as exc:
        assert exc.source == "generated.yaml" and exc.field, exc
        return
    assert 0.0 < mission.duration <= 7200.0
    for t in (0.0, mission.duration / 2, mission.duration):
        ref = mission.trajectory.update(t)
        assert all(math.isfinite(v) for v in (*ref.position, *ref.attitude))
        assert abs(ref.attitude[1]) <= math.radians(90.0 - SINGULARITY_MARGIN_DEG) + 1e-9
