"""One run of a campaign flown in this process: its documents, the plant, one results row.

:func:`fly_run` is what a worker executes. It never raises for a bad draw or a flight that
goes wrong: the row says why (``reason``, a loss-of-control abort first) and counts as
failed, so one run cannot stop a campaign of thousands.

Every row also says whether its draw's plant can fly the mission's reference within the
actuator limits less a margin (:mod:`autopilot.mission.feasibility`), before flying it:
``trim_feasible`` (True, False, or None when unknown), ``trim_margin`` (the worst need over
its margined limit along the reference, <= 1 feasible) and ``trim_limit`` (what binds, where).
They follow from the spec and the run index alone (:func:`draw_trim`), so a results table
written without them gets them recomputed.
"""

from __future__ import annotations

import math
import time
from typing import Any

from autopilot.config import ConfigError
from autopilot.mission.feasibility import mission_feasibility
from autopilot.mission.schema import Mission, mission_from_dict
from autopilot.vehicle.airframe import Airframe, airframe_from_dict
from harness.campaign.adaptation import ADAPTATION_METRICS, adaptation_metrics
from harness.campaign.sampling import RunDocuments, run_documents
from harness.campaign.spec import CampaignSpec
from harness.campaign.table import METRICS
from harness.inprocess import fly_in_process
from sitl.plant import Plant
from sitl.scenario import SimConfig

OUTCOME = ("passed", "completed", "samples", "sim_time_s", "wall_time_s", "reason")
TRIM = ("trim_feasible", "trim_margin", "trim_limit")  # the draw's feasibility, per row
LOSS_OF_CONTROL = "loss of control"  # how autopilot.flight.abort's reasons begin
# the states' ages (autopilot.flight.metrics): in a row for the MAVLink replay's comparison,
# not a column of the results table
AGES = ("state_age_median_ms", "state_age_max_ms")


def columns(spec: CampaignSpec) -> list[str]:
    """The results table's columns, in order."""
    return ["index", "law", "plant_seed", *[d.name for d in spec.parameters], *METRICS,
            *OUTCOME, *TRIM, *ADAPTATION_METRICS]


def unknown_trim(why: str) -> dict[str, Any]:
    """The trim columns of a draw whose feasibility is not known, and why."""
    return {"trim_feasible": None, "trim_margin": math.nan, "trim_limit": f"unknown: {why}"}


def trim_columns(mission: Mission, plant_airframe: Airframe) -> dict[str, Any]:
    """The trim columns of a mission flown by a (perturbed) plant airframe."""
    f = mission_feasibility(mission, plant_airframe)
    return {"trim_feasible": f.feasible, "trim_margin": f.ratio, "trim_limit": f.text()}


def _parsed(docs: RunDocuments, source: str) -> tuple[Mission, Airframe]:
    return (mission_from_dict(docs.mission, source),
            airframe_from_dict(docs.airframe, f"{source} (run {docs.index})"))


def draw_trim(spec: CampaignSpec, index: int) -> dict[str, Any]:
    """The trim columns of run ``index`` without flying it (every law flies the same draw)."""
    try:
        return trim_columns(*_parsed(run_documents(spec, index, spec.law_names[0]),
                                     spec.mission_source))
    except ConfigError as exc:
        return unknown_trim(f"invalid draw: {exc}")


def _reason(failures: list[str], events: list[str]) -> str:
    """The row's reason: the loss-of-control abort (an event, not an acceptance failure), then
    the failures."""
    aborts = [e[e.index(LOSS_OF_CONTROL):] for e in events if LOSS_OF_CONTROL in e][:1]
    return "; ".join(aborts + failures) or "passed"


def fly_documents(docs: RunDocuments, source: str) -> dict[str, Any]:
    """Fly one run's documents in process; the results row (metrics NaN when unscored)."""
    row: dict[str, Any] = {"index": docs.index, "law": docs.law, "plant_seed": docs.plant_seed,
                           **docs.draw}
    wall0 = time.perf_counter()
    trim = unknown_trim("invalid draw")
    try:
        mission, plant_airframe = _parsed(docs, source)
        trim = trim_columns(mission, plant_airframe)
        sim = SimConfig.from_dict(docs.mission.get("sim"), docs.mission.get("initial"), source)
        result = fly_in_process(mission, Plant(plant_airframe, sim))
    except ConfigError as exc:
        return {**row, **dict.fromkeys((*METRICS, *AGES), math.nan), "passed": False,
                "completed": False, "samples": 0, "sim_time_s": 0.0,
                "wall_time_s": time.perf_counter() - wall0,
                "reason": f"invalid draw: {exc}", **trim,
                **dict.fromkeys(ADAPTATION_METRICS, math.nan)}
    m = result.metrics
    return {**row, **{k: float(m.get(k, math.nan)) for k in (*METRICS, *AGES)},
            "passed": result.passed, "completed": result.completed,
            "samples": int(m.get("samples", 0)), "sim_time_s": result.sim_time_s,
            "wall_time_s": result.wall_time_s,
            "reason": _reason(result.failures, result.events), **trim,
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
