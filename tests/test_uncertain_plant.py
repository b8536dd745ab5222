"""The shipped disturbed missions keep their acceptance on a plant the controller does not know.

The controller flies the mission's nominal airframe; the plant is 12 % heavier with its centre
of mass 1.5 cm aft of the pivots and 3 cm below them (a vehicle weighed and balanced by eye),
and its sensors are 8 ms late: the disturbed pitched hover and helix hold the mission's own
acceptance, tilt-rate criteria included. With the centre of mass 1.2 cm off the pivot line
(0.7-0.9 N m of pitch torque, within the fans' drag-torque authority at level and at 30 deg)
the steady-disturbance estimate is what holds the attitude: without it the pitch keeps a
steady error past 1 deg. Flown in process through the campaign engine (the documents a
campaign flies).
"""

from __future__ import annotations

import pytest
from processes import ROOT

from sitl.campaign.run import fly_run
from sitl.campaign.spec import campaign_from_dict

PLANT = {"mass_scale": 1.12, "com_s_m": 0.015, "com_h_m": 0.03, "sensor_latency_s": 0.008}
STEADY_PLANT = {**PLANT, "com_s_m": 0.012, "com_h_m": 0.0}


def _fly(mission: str, law: dict | None = None, plant: dict | None = None):
    plant = plant or PLANT
    spec = campaign_from_dict(
        {"name": "uncertain", "mission": f"mission_files/{mission}.yaml", "runs": 1, "seed": 3,
         "laws": {"flown": law or {}},
         "parameters": {k: {"value": v} for k, v in plant.items()}},
        "uncertain.yaml", ROOT)
    return fly_run(spec, 0, "flown")


@pytest.mark.parametrize("mission", ["pitch_hover_30_disturbed", "helix_disturbed"])
def test_the_disturbed_missions_pass_on_a_heavier_plant_with_its_centre_of_mass_off(mission):
    row = _fly(mission)
    assert row["passed"], row["reason"]


def test_a_centre_of_mass_off_the_pivots_leaves_a_steady_error_only_without_the_estimate():
    without = _fly("pitch_hover_30", {"bias": {"gain_per_s2": 0}}, STEADY_PLANT)
    with_estimate = _fly("pitch_hover_30", None, STEADY_PLANT)
    assert with_estimate["passed"], with_estimate["reason"]
    assert without["rms_attitude_deg"] > 1.0 > 4 * with_estimate["rms_attitude_deg"]
