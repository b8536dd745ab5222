"""Run ``index`` of a campaign: its parameter draw and the documents it flies.

Every draw comes from ``numpy.random.default_rng([seed, index])``, so run K is the same
whatever ran before it, on whichever worker: first the plant's seed (sensor noise and
turbulence), then the parameters in the spec's order. Every law flies the same draw.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from harness.campaign.parameters import PARAMETERS, Draw, apply_draw
from harness.campaign.spec import CampaignSpec, Distribution

_SEED_LIMIT = 2**31 - 1  # sim.seed range of a mission file


@dataclass(frozen=True)
class RunDocuments:
    """What run ``index`` flies with one law, as the files a MAVLink replay writes."""

    index: int
    law: str
    plant_seed: int
    draw: Draw  # parameter name -> value
    mission: dict  # mission mapping: controller of the law, perturbed sim: and initial:
    airframe: dict  # the plant's airframe mapping (perturbed)


def _sample(d: Distribution, rng: np.random.Generator) -> float:
    p = PARAMETERS[d.name]
    if d.kind == "value":
        return d.args[0]
    if d.kind == "choice":
        return float(d.args[int(rng.integers(len(d.args)))])
    if d.kind == "uniform":
        return float(rng.uniform(d.args[0], d.args[1]))
    return float(np.clip(rng.normal(d.args[0], d.args[1]), p.minimum, p.maximum))


def draw_run(spec: CampaignSpec, index: int) -> tuple[int, Draw]:
    """The plant seed and the parameter values of run ``index``."""
    rng = np.random.default_rng([spec.seed, index])
    plant_seed = int(rng.integers(_SEED_LIMIT))
    return plant_seed, {d.name: _sample(d, rng) for d in spec.parameters}


def run_documents(spec: CampaignSpec, index: int, law: str) -> RunDocuments:
    """The mission and plant airframe mappings of run ``index`` flown with ``law``."""
    plant_seed, draw = draw_run(spec, index)
    mission = spec.mission_for(law)
    docs = {"airframe": copy.deepcopy(spec.airframe_data),
            "sim": copy.deepcopy(mission.get("sim") or {}),
            "initial": copy.deepcopy(mission.get("initial") or {})}
    apply_draw(docs, draw)
    docs["sim"]["seed"] = plant_seed
    docs["airframe"]["name"] = f"{spec.airframe_data.get('name', 'airframe')}-run{index}"
    mission["sim"], mission["initial"] = docs["sim"], docs["initial"]
    return RunDocuments(index, law, plant_seed, draw, mission, docs["airframe"])
