"""``--replay-run K``: run K of a campaign flown again over MAVLink in lockstep SITL.

The run's documents (:func:`harness.campaign.sampling.run_documents`) are written as files, a
mission (the law's controller, the perturbed ``sim:`` and ``initial:``, the nominal airframe
for the controller) and the plant's airframe, and flown with ``dualduct sim`` (two processes
over UDP, the SITL given ``--airframe``). Its metrics are compared with the in-process ones,
and so are the states' ages (:data:`AGES`: the autopilot's ``VehicleState.age_s``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml

from autopilot.flight.flight_config import FlightConfig
from autopilot.mission.schema import load_mission
from harness.campaign.sampling import run_documents
from harness.campaign.single_run import AGES, fly_documents
from harness.campaign.spec import CampaignSpec
from harness.campaign.table import METRICS
from harness.sim import sim

TOLERANCE = 1e-6  # largest difference of a metric between the two paths


def replay_run(spec: CampaignSpec, index: int, law: str, folder: str | Path,
               ) -> dict[str, Any]:
    """Fly run ``index`` with ``law`` both in process and over MAVLink; compare the metrics.

    Returns
    -------
    dict
        ``in_process`` and ``mavlink`` rows of metrics, ``max_difference``, ``match``
        (within :data:`TOLERANCE`), the run folder and the files written.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    docs = run_documents(spec, index, law)
    mission_file = folder / f"run{index}-{law}.yaml"
    airframe_file = folder / f"run{index}-plant-airframe.yaml"
    mission_file.write_text(yaml.safe_dump(docs.mission, sort_keys=False))
    airframe_file.write_text(yaml.safe_dump(docs.airframe, sort_keys=False))
    local = fly_documents(docs, spec.mission_source)
    summary = sim(load_mission(mission_file), folder, True, [], FlightConfig(),
                  # the ideal flight controller: the in-process engine's (no firmware's stamps)
                  sitl_args=["--firmware", "ideal", "--airframe", str(airframe_file)],
                  report=False)
    flown = summary.get("metrics") or {}
    wire = {k: float(flown.get(k, math.nan)) for k in (*METRICS, *AGES)}
    wire["passed"] = bool(summary.get("passed"))
    diffs = [abs(local[k] - wire[k]) for k in (*METRICS, *AGES)
             if math.isfinite(local[k]) or math.isfinite(wire[k])]
    worst = max((d if math.isfinite(d) else math.inf for d in diffs), default=0.0)
    return {"index": index, "law": law, "draw": docs.draw,
            "in_process": {k: local[k] for k in (*METRICS, *AGES, "passed")}, "mavlink": wire,
            "max_difference": worst,
            "match": worst <= TOLERANCE and local["passed"] == wire["passed"],
            "folder": str(folder), "mission_file": str(mission_file),
            "airframe_file": str(airframe_file), "mavlink_completed": summary.get("completed")}
