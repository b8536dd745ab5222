"""The shipped disturbed missions keep their acceptance on a plant the controller does not know.

The controller flies the mission's nominal airframe; the plant is 12 % heavier with its centre
of mass 1.5 cm aft of the pivots and 3 cm below them (a vehicle weighed and balanced by eye),
and its sensors are 8 ms late: the disturbed pitched hover and helix hold the mission's own
acceptance, tilt-rate criteria included. With the centre of mass 1.2 cm off the pivot line
(0.7-0.9 N m of pitch torque, within the fans' drag-torque authority at level and at 30 deg)
the steady-disturbance estimate is what holds the attitude: without it the pitch keeps a
steady error past 1 deg. With 8 ms of sensor latency, doubled noise and small biases the
pitched hover's tilt commands stay within what the servos follow. Flown in process through
the campaign engine (the documents a campaign flies).
"""

from __future__ import annotations

import pytest
from processes import ROOT

from harness.campaign.single_run import fly_run
from harness.campaign.spec import campaign_from_dict

pytestmark = pytest.mark.slow  # each test flies whole shipped missions

PLANT = {"mass_scale": 1.12, "com_s_m": 0.015, "com_h_m": 0.03, "sensor_latency_s": 0.008}
STEADY_PLANT = {**PLANT, "com_s_m": 0.012, "com_h_m": 0.0}
# late, noisy and biased sensors on the nominal airframe
LATE_SENSORS = {"sensor_latency_s": 0.008, "sensor_noise_scale": 2.0, "roll_bias_deg": 0.3,
                "pitch_bias_deg": -0.3, "position_bias_m": 0.01}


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


def test_late_noisy_sensors_leave_the_tilt_commands_within_the_servos_rates():
    row = _fly("pitch_hover_30", None, LATE_SENSORS)
    assert row["passed"], row["reason"]
    # with the pitch low-pass at 10 Hz, as before, the same flight moves its tilts too fast
    fast = _fly("pitch_hover_30", {"accel_filter_hz": [20, 10, 20, 4, 4, 4]}, LATE_SENSORS)
    assert fast["tilt_rate_rms_share"] > 0.25 > row["tilt_rate_rms_share"]
