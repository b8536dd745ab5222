"""``dualduct tune``: a law's gains tuned on a small Monte Carlo set of the campaign engine.

The tuning set is a campaign of ``runs`` draws (a spec's parameters, or none: only the plant's
noise seed varies) flown in process, with its own ``seed``: keep it apart from the seed of the
campaign that later compares the laws, so the comparison is held out. Every candidate flies the
same draws (common random numbers), so the cost is a deterministic function of the gains.

The knobs are log-scale factors on groups of the law's gains (:data:`KNOBS`), starting from the
mission's values, so one step means the same relative change for every group. The search is
scipy's Nelder-Mead on those factors, bounded to 1/8..8 of the start, with ``budget`` cost
evaluations. The cost (:func:`cost`) is stated in units of the mission's acceptance::

    p90(RMS position) / limit + p90(RMS attitude) / limit
      + 10 x mean saturation share
      + 4 x max(0, p90(tilt-rate RMS share) / its limit - 1)
      + 4 x max(0, p90(tilt-rate p99 share) / its limit - 1)
      + 20 x share of runs that did not complete (crashed, aborted, NaN)

so a law that meets the acceptance on nine draws in ten scores below 2, and a command the servos
cannot follow costs as much as a missed limit.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.config import load_yaml
from autopilot.mission.schema import mission_from_dict
from harness.campaign.execution import execute
from harness.campaign.spec import CampaignSpec, campaign_from_dict

TUNABLE = ("pid", "nominal", "robust", "adaptive")
MAX_FACTOR = 8.0  # the search stays within 1/8..8 of the starting gains
_ROT, _TRANS = (0, 1, 2), (3, 4, 5)  # roll, pitch, yaw; north, east, down


@dataclass(frozen=True)
class Knob:
    """One group of gains scaled together."""

    name: str
    key: str  # controller key (``L1``, ``L2``) or PidGains field under ``pid:``
    indices: tuple[int, ...]  # elements of the vector it scales


_TRACKING = (Knob("L1_rotation", "L1", _ROT), Knob("L1_translation", "L1", _TRANS),
             Knob("L2_rotation", "L2", _ROT), Knob("L2_translation", "L2", _TRANS))
_PID = (Knob("pos_p", "pos_p", (0, 1, 2)), Knob("vel_p", "vel_p", (0, 1, 2)),
        Knob("vel_i", "vel_i", (0, 1, 2)), Knob("att_p", "att_p", (0, 1, 2)),
        Knob("rate_p", "rate_p", (0, 1, 2)), Knob("rate_i", "rate_i", (0, 1, 2)))
KNOBS = {"pid": _PID, "nominal": _TRACKING, "robust": _TRACKING, "adaptive": _TRACKING}


@dataclass
class TuneResult:
    """What a tuning produced."""

    law: str
    block: dict[str, Any]  # the tuned controller keys (over the mission's controller:)
    start_cost: float
    best_cost: float
    factors: dict[str, float]  # knob -> multiplier of the starting gains
    history: list[dict[str, Any]] = field(default_factory=list)  # one row per evaluation
    runs: int = 0
    seed: int = 0


def start_gains(law: str, mission: dict[str, Any], source: str = "(mission)",
                ) -> dict[str, list[float]]:
    """The starting values of every key the law's knobs scale: the mission's ``controller:``
    as the autopilot reads it (its defaults where the block is silent)."""
    config = mission_from_dict(mission, source).controller
    if law == "pid":
        return {k.key: [float(v) for v in getattr(config.pid, k.key)] for k in _PID}
    return {"L1": [float(v) for v in config.l1], "L2": [float(v) for v in config.l2]}


def block_for(law: str, start: dict[str, list[float]], factors: np.ndarray) -> dict[str, Any]:
    """The controller keys of ``law`` with each knob's gains times its factor."""
    gains = copy.deepcopy(start)
    for knob, f in zip(KNOBS[law], factors, strict=True):
        for i in knob.indices:
            gains[knob.key][i] = round(gains[knob.key][i] * float(f), 4)
    if law == "pid":
        return {"law": "pid", "pid": gains}
    return {"law": law, **gains}


def cost(rows: list[dict[str, Any]], limits: dict[str, float]) -> float:
    """The tuning cost of one candidate's rows (module docstring); lower is better."""
    def p90(key: str, limit: float) -> float:
        values = np.array([r[key] for r in rows], dtype=float)
        values = np.where(np.isfinite(values), values, 10.0 * limit)  # unscored: far off
        return float(np.percentile(values, 90)) / limit

    failed = sum(not r["completed"] or not math.isfinite(r["rms_position_m"]) for r in rows)
    sat = np.array([r["saturation_share"] for r in rows], dtype=float)
    return (p90("rms_position_m", limits["rms_position_m"])
            + p90("rms_attitude_deg", limits["rms_attitude_deg"])
            + 10.0 * float(np.mean(np.where(np.isfinite(sat), sat, 1.0)))
            + 4.0 * max(0.0, p90("tilt_rate_rms_share", limits["tilt_rate_rms_share"]) - 1.0)
            + 4.0 * max(0.0, p90("tilt_rate_p99_share", limits["tilt_rate_p99_share"]) - 1.0)
            + 20.0 * failed / len(rows))


def tuning_spec(mission: str | Path, runs: int, seed: int,
                campaign: str | Path | None = None) -> CampaignSpec:
    """The tuning set: ``campaign``'s parameters (none when omitted) over ``mission``."""
    mission = Path(mission).resolve()
    data: dict[str, Any] = {"parameters": {}}
    base = mission.parent
    source = str(mission)
    if campaign is not None:
        data = dict(load_yaml(campaign) or {})
        base = Path(campaign).parent
        source = str(campaign)
    data.update({"name": f"tune-{mission.stem}", "mission": str(mission), "runs": runs,
                 "seed": seed, "laws": {"candidate": {}}})
    return campaign_from_dict(data, source, base)


def tune(mission: str | Path, law: str, *, runs: int = 12, seed: int = 7,
         campaign: str | Path | None = None, budget: int = 40, workers: int | None = None,
         start_block: dict[str, Any] | None = None,
         progress: Callable[[int, float, float], None] | None = None) -> TuneResult:
    """Tune ``law``'s gains on ``mission`` (module docstring).

    Parameters
    ----------
    mission : str or Path
        The mission YAML; its ``controller:`` gives the starting gains.
    law : str
        One of :data:`TUNABLE`.
    runs, seed : int
        Size and seed of the tuning set.
    campaign : str or Path, optional
        A campaign spec whose ``parameters:`` perturb the tuning set.
    budget : int
        Cost evaluations (each flies ``runs`` flights).
    workers : int, optional
        Local worker processes.
    start_block : dict, optional
        Controller keys over the mission's to start from (a previous tuning's block).
    progress : callable, optional
        ``progress(evaluation, cost, best_cost)`` after every evaluation.
    """
    from scipy.optimize import minimize

    if law not in TUNABLE:
        raise ValueError(f"law must be one of {', '.join(TUNABLE)}, got {law!r}")
    spec = tuning_spec(mission, runs, seed, campaign)
    if start_block:
        data = copy.deepcopy(spec.mission_data)
        data["controller"] = {**(data.get("controller") or {}), **start_block}
        spec = replace(spec, mission_data=data)
    acc = mission_from_dict(spec.mission_data, spec.mission_source).acceptance
    limits = {k: float(getattr(acc, k)) for k in ("rms_position_m", "rms_attitude_deg",
                                                  "tilt_rate_rms_share", "tilt_rate_p99_share")}
    start = start_gains(law, spec.mission_data, spec.mission_source)
    result = TuneResult(law, block_for(law, start, np.ones(len(KNOBS[law]))), math.nan,
                        math.inf, {}, runs=runs, seed=seed)
    bound = math.log(MAX_FACTOR)

    def evaluate(x: np.ndarray) -> float:
        factors = np.exp(np.clip(x, -bound, bound))
        block = block_for(law, start, factors)
        candidate = replace(spec, laws=(("candidate", block),))
        rows = list(execute(candidate, [(i, "candidate") for i in range(runs)],
                            workers=workers))
        c = cost(rows, limits)
        result.history.append({"evaluation": len(result.history), "cost": c,
                               **{k.name: float(f) for k, f in zip(KNOBS[law], factors,
                                                                    strict=True)},
                               "passed": sum(bool(r["passed"]) for r in rows)})
        if len(result.history) == 1:
            result.start_cost = c
        if c < result.best_cost:
            result.best_cost, result.block = c, block
            result.factors = {k.name: float(f) for k, f in zip(KNOBS[law], factors,
                                                                strict=True)}
        if progress is not None:
            progress(len(result.history), c, result.best_cost)
        return c

    n = len(KNOBS[law])
    simplex = np.vstack([np.zeros(n), 0.5 * np.eye(n)])  # x1.65 along each knob
    minimize(evaluate, np.zeros(n), method="Nelder-Mead",
             options={"maxfev": budget, "initial_simplex": simplex, "xatol": 0.05,
                      "fatol": 0.01})
    return result

