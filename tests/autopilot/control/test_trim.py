"""Hover trim: feasible on the default airframe, not on thesis Table 1."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from autopilot.control.allocation import join
from autopilot.control.model import ControlModel
from autopilot.control.trim import hover_trim
from autopilot.frames import flip
from autopilot.vehicle.airframe import load_airframe


@pytest.mark.parametrize("pitch", [30.0, 45.0, 60.0])
def test_default_pitched_hover_is_feasible_and_balanced(pitch):
    af = load_airframe("default")
    trim = hover_trim(af, 0.0, math.radians(pitch))
    assert trim.feasible and not trim.violations
    # zero torque and the weight straight up, checked through the model's forward dynamics
    model = ControlModel(af)
    q = [0.0, *flip((0.0, math.radians(pitch), 0.0))[1:], 0.0, 0.0, 0.0]
    acc = model.accelerations(q, [0.0] * 6, join(trim.command))
    assert np.allclose(acc, 0.0, atol=1e-9)
    assert trim.command.alpha == pytest.approx((math.radians(pitch),) * 2)  # ducts vertical


def test_thesis_table_pitched_hover_is_infeasible_and_says_how_far():
    trim = hover_trim(load_airframe("thesis_table"), 0.0, math.radians(30))
    assert not trim.feasible
    assert min(trim.command.thrust) > 300.0  # hundreds of newtons per duct
    assert any("T1 needs" in v and "limit 60.0 N" in v for v in trim.violations)


@pytest.mark.process
def test_trim_cli_json():
    r = subprocess.run([sys.executable, "-m", "autopilot", "trim", "--airframe", "thesis_table",
                        "--attitude", "0", "45", "0", "--json"], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 1  # infeasible: the JSON is still printed
    out = json.loads(r.stdout)
    assert out["feasible"] is False and out["thrust_n"][0] > 60.0
