"""Airframe loading and validation: every bad file names its field."""

import copy
import subprocess
import sys

import pytest
import yaml

from autopilot.config import ConfigError
from autopilot.vehicle.airframe import AIRFRAME_DIR, airframe_from_dict, load_airframe


@pytest.fixture
def raw():
    return yaml.safe_load((AIRFRAME_DIR / "default.yaml").read_text())


def test_packaged_airframes_load_with_thesis_values():
    d = load_airframe("default")
    t = load_airframe("thesis_table")
    assert (d.mass, d.ixx, d.iyy, d.izz, d.l) == (6.5, 0.204, 0.296, 0.249, 0.675)
    assert (d.s, d.h) == (0.0, 0.0) and (t.s, t.h) == (0.10, 0.8)
    assert d.alpha.maximum == pytest.approx(1.7453292519943295)
    assert [c.function for c in d.outputs] == ["T1", "T2", "alpha1", "alpha2", "beta1", "beta2"]


def test_the_gear_half_width_is_read_and_defaults_to_the_pivot_distance(raw):
    assert load_airframe("default").gear_half_width == 0.675
    raw["geometry_m"]["gear_half_width"] = 0.4
    assert airframe_from_dict(raw, "wide.yaml").gear_half_width == 0.4
    raw["geometry_m"].pop("gear_half_width")
    raw["geometry_m"]["l"] = 0.5
    assert airframe_from_dict(raw, "no_gear.yaml").gear_half_width == 0.5


@pytest.mark.parametrize("mutate, field", [
    (lambda r: r.update(colour="red"), "colour"),
    (lambda r: r.pop("mass_kg"), "mass_kg"),
    (lambda r: r.update(mass_kg="heavy"), "mass_kg"),
    (lambda r: r.update(mass_kg=-1.0), "mass_kg"),
    (lambda r: r["inertia_kg_m2"].update(ixx=float("nan")), "inertia_kg_m2.ixx"),
    (lambda r: r["actuators"]["alpha"].update(max_deg=-120.0), "actuators.alpha.max_deg"),
    (lambda r: r["actuators"]["beta"].update(rate_deg_s=0), "actuators.beta.rate_deg_s"),
    (lambda r: r["actuators"]["thrust_n"].update(min=-5.0), "actuators.thrust_n.min"),
    (lambda r: r["actuators"]["thrust_n"].update(min=2.0), "actuators.thrust_n.min"),
    (lambda r: r["fan"].update(drag_torque_ratio_m=0.0), "fan.drag_torque_ratio_m"),
    (lambda r: r["geometry_m"].update(gear_half_width=0.0), "geometry_m.gear_half_width"),
    (lambda r: r["outputs"][0].update(function="T3"), "outputs[0].function"),
    (lambda r: r["outputs"][1].update(channel=1), "outputs"),
    (lambda r: r["outputs"][2].update(pwm_trim=2100), "outputs[2].pwm_trim"),
])
def test_bad_fields_are_named(raw, mutate, field):
    bad = copy.deepcopy(raw)
    mutate(bad)
    with pytest.raises(ConfigError) as err:
        airframe_from_dict(bad, "bad.yaml")
    assert err.value.field == field
    assert str(err.value).startswith(f"bad.yaml: {field}")


def test_non_utf8_file_is_a_config_error(tmp_path):
    p = tmp_path / "latin1.yaml"
    p.write_bytes("name: caf\xe9\n".encode("latin-1"))
    with pytest.raises(ConfigError, match="not a UTF-8 text file"):
        load_airframe(p)


def test_broken_yaml_and_missing_file(tmp_path):
    p = tmp_path / "broken.yaml"
    p.write_text("name: x\nmass_kg: [1, 2\n")
    with pytest.raises(ConfigError, match="invalid YAML"):
        load_airframe(p)
    with pytest.raises(ConfigError, match="no such airframe"):
        load_airframe("no_such_frame")


@pytest.mark.process
def test_cli_exits_2_with_one_line(tmp_path):
    p = tmp_path / "frame.yaml"
    p.write_text("name: x\n")
    r = subprocess.run([sys.executable, "-m", "autopilot", "trim", "--airframe", str(p)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert "mass_kg: is required" in r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
