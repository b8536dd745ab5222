"""The mission's ``initial:`` block has one reader (:mod:`autopilot.mission.initial`): the
mission schema and the SITL's scenario accept and refuse the same blocks, naming file and
field alike, and start from the same state."""

from __future__ import annotations

import copy
import math
from typing import Any

import pytest
import yaml
from processes import ROOT

from autopilot.config import ConfigError
from autopilot.mission.initial import MAX_POSITION_M, InitialState
from autopilot.mission.schema import mission_from_dict
from sitl.scenario import SimConfig

pytestmark = pytest.mark.unit

BASE = yaml.safe_load((ROOT / "mission_files" / "pitch_hover_30.yaml").read_text())


def _both_refuse(initial: dict[str, Any]) -> tuple[ConfigError, ConfigError]:
    data = copy.deepcopy(BASE)
    data["initial"] = initial
    with pytest.raises(ConfigError) as mission:
        mission_from_dict(data, "m.yaml")
    with pytest.raises(ConfigError) as scenario:
        SimConfig.from_dict(data.get("sim"), initial, "m.yaml")
    return mission.value, scenario.value


@pytest.mark.parametrize("initial, field", [
    ({"position_m": [2 * MAX_POSITION_M, 0, 0]}, "initial.position_m[0]"),
    ({"position_m": [0, 0, 0.5]}, "initial.position_m[2]"),
    ({"attitude_deg": [0, 91, 0]}, "initial.attitude_deg[1]"),
    ({"velocity_m_s": [0, 0, 2000]}, "initial.velocity_m_s[2]"),
    ({"rates_deg_s": [1e5, 0, 0]}, "initial.rates_deg_s[0]"),
    ({"velocity": [0, 0, 0]}, "initial.velocity"),
])
def test_the_mission_and_the_sitl_refuse_the_same_block_with_the_same_error(
        initial: dict[str, Any], field: str) -> None:
    mission, scenario = _both_refuse(initial)
    assert (mission.source, mission.field) == ("m.yaml", field)
    assert str(mission) == str(scenario)


def test_the_mission_and_the_plant_start_from_the_same_state() -> None:
    initial = {"position_m": [1.5, -2.0, -3.0], "velocity_m_s": [0.1, 0, 0],
               "attitude_deg": [5.0, -30.0, 170.0], "rates_deg_s": [0, 2.0, 0]}
    data = copy.deepcopy(BASE)
    data["initial"] = initial
    mission = mission_from_dict(data, "m.yaml")
    state = SimConfig.from_dict(None, initial, "m.yaml").initial
    deg = math.pi / 180.0
    assert state == InitialState((1.5, -2.0, -3.0), (0.1, 0.0, 0.0),
                                 (5.0 * deg, -30.0 * deg, 170.0 * deg), (0.0, 2.0 * deg, 0.0))
    assert (mission.initial.position, mission.initial.attitude) == \
        (state.position_m, state.attitude_rad)
