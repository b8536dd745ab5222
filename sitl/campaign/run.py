"""One run of a campaign flown in this process: its documents, the plant, one results row.

:func:`fly_run` is what a worker executes. It never raises for a bad draw or a flight that
goes wrong: the row says why (``reason``) and counts as failed, so one run cannot stop a
campaign of thousands.
"""

from __future__ import annotations

import math
import time
from typing import Any

from autopilot.config import ConfigError
from autopilot.mission.schema import mission_from_dict
from autopilot.vehicle.airframe import airframe_from_dict
from sitl.campaign.adaptation import METRICS as ADAPTATION
from sitl.campaign.adaptation import adaptation_metrics
from sitl.campaign.sampling import RunDocuments, run_documents
from sitl.campaign.spec import CampaignSpec
from sitl.inprocess import fly_in_process
from sitl.plant import Plant
from sitl.scenario import SimConfig

METRICS = ("rms_position_m", "max_position_m", "rms_attitude_deg", "max_attitude_deg",
           "saturation_share", "tilt_rate_rms_share", "tilt_rate_p99_share",
           "final_rho_hat")  # autopilot.flight.metrics, per row
OUTCOME = ("passed", "completed", "samples", "sim_time_s", "wall_time_s", "reason")
# the states' ages (autopilot.flight.metrics): in a row for the MAVLink replay's comparison,
# not a column of the results table
AGES = ("state_age_median_ms", "state_age_max_ms")


def columns(spec: CampaignSpec) -> list[str]:
    """The results table's columns, in order."""
    return ["index", "law", "plant_seed", *[d.name for d in spec.parameters], *METRICS,
            *OUTCOME, *ADAPTATION]


def fly_documents(docs: RunDocuments, source: str) -> dict[str, Any]:
    """Fly one run's documents in process; the results row (metrics NaN when unscored)."""
    row: dict[str, Any] = {"index": docs.index, "law": docs.law, "plant_seed": docs.plant_seed,
                           **docs.draw}
    wall0 = time.perf_counter()
    try:
        mission = mission_from_dict(docs.mission, source)
        plant_airframe = airframe_from_dict(docs.airframe, f"{source} (run {docs.index})")
        sim = SimConfig.from_dict(docs.mission.get("sim"), docs.mission.get("initial"), source)
        result = fly_in_process(mission, Plant(plant_airframe, sim))
    except ConfigError as exc:
        return {**row, **dict.fromkeys((*METRICS, *AGES), math.nan), "passed": False,
                "completed": False, "samples": 0, "sim_time_s": 0.0,
                "wall_time_s": time.perf_counter() - wall0,
                "reason": f"invalid draw: {exc}", **dict.fromkeys(ADAPTATION, math.nan)}
    m = result.metrics
    return {**row, **{k: float(m.get(k, math.nan)) for k in (*METRICS, *AGES)},
            "passed": result.passed, "completed": result.completed,
            "samples": int(m.get("samples", 0)), "sim_time_s": result.sim_time_s,
            "wall_time_s": result.wall_time_s,
            "reason": "; ".join(result.failures) if result.failures else "passed",
            **adaptation_metrics(mission, result.log, sim.disturbance)}


def fly_run(spec: CampaignSpec, index: int, law: str) -> dict[str, Any]:
    """Fly run ``index`` of ``spec`` with ``law``; returns its results row.

    Parameters
    ----------
    spec : CampaignSpec
    index : int
        Run index, 0 <= index < spec.runs.
    law : str
        One of ``spec.law_names``.
    """
    return fly_documents(run_documents(spec, index, law), spec.mission_source)
