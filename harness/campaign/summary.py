"""The campaign's summary: pass rate with its confidence interval, percentiles, worst runs.

Per law: the pass rate with the Wilson score interval (good at rates near 0 or 1, where the
normal approximation fails; Wilson 1927), percentiles of the RMS position and attitude errors,
and the worst runs by RMS position with their indices and parameters. With several laws, a
paired comparison: every law flew the same draws, so for each pair the share of runs where one
has the smaller RMS position error, and the median of the differences. A run's acceptance ratio
is its largest metric over its limit (RMS position, RMS attitude, max position; above 1 fails,
unscored is infinite). A parameter's influence is the spread (largest minus smallest) of the
pass rate over equal-count bins of its values, what ``pass_rate.png`` shows: it sees effects
that peak inside the range (a centre-of-mass offset of either sign) where a rank correlation
sees none; with n runs per bin its noise floor is about 2 / sqrt(n). ``adaptation``: the
per-channel estimate against the injected disturbance's bound
(:func:`harness.campaign.adaptation.adaptation_summary`).

Feasibility (the rows' trim columns, :mod:`harness.campaign.single_run`): each law's pass rate and
its interval over all draws and again over the trim-feasible draws alone (a draw whose plant cannot
fly the reference within the margined limits is no test of the law), with the infeasible and
unknown counts and the loss-of-control aborts among feasible draws; ``trim`` lists every
infeasible draw with what binds, and groups them by it (:func:`trim_summary`).
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

from autopilot.mission.feasibility import SAMPLE_STEP_S, THRUST_SHARE, TILT_MARGIN_DEG
from harness.campaign.adaptation import adaptation_summary
from harness.campaign.single_run import LOSS_OF_CONTROL

PERCENTILES = (50, 90, 95, 99)
BINS = 8  # equal-count bins of a parameter's values
Z_95 = 1.959963984540054  # two-sided 95 % normal quantile
WORST = 5  # worst runs listed per law


def wilson_interval(passed: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``passed / n`` (``(0, 1)`` for n = 0)."""
    if n == 0:
        return 0.0, 1.0
    p = passed / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def _percentiles(values: np.ndarray) -> dict[str, float | None]:
    finite = values[np.isfinite(values)]
    out: dict[str, float | None] = {f"p{q}": (float(np.percentile(finite, q)) if finite.size
                                              else None) for q in PERCENTILES}
    out["max"] = float(finite.max()) if finite.size else None
    return out


Limits = dict[str, float]  # metric -> acceptance limit (Acceptance's fields)
LIMITED = ("rms_position_m", "rms_attitude_deg", "max_position_m")


def acceptance_ratio(row: dict[str, Any], limits: Limits) -> float:
    """The largest metric / limit of a run (> 1 fails); inf when unscored."""
    ratios = [row[k] / limits[k] for k in LIMITED if math.isfinite(limits[k]) and limits[k] > 0]
    if any(not math.isfinite(x) for x in ratios) or not row.get("samples", 1):
        return math.inf
    return max(ratios, default=0.0)


def binned_pass_rate(x: np.ndarray, passed: np.ndarray, bins: int = BINS,
                     ) -> tuple[list[float], list[float]]:
    """Mean parameter value and pass rate of each equal-count bin of ``x``."""
    edges = np.unique(np.quantile(x, np.linspace(0.0, 1.0, bins + 1)))
    if len(edges) < 2:
        return [], []
    which = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
    used = [b for b in range(len(edges) - 1) if (which == b).any()]
    return ([float(x[which == b].mean()) for b in used],
            [float(passed[which == b].mean()) for b in used])


def influence(rows: list[dict[str, Any]], varied: list[str]) -> dict[str, float]:
    """Spread of the binned pass rate of each varied parameter, largest first."""
    passed = np.array([bool(r["passed"]) for r in rows], dtype=float)
    out = {}
    for name in varied:
        _, rates = binned_pass_rate(np.array([r[name] for r in rows], dtype=float), passed)
        out[name] = float(max(rates) - min(rates)) if len(rates) > 1 else 0.0
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def trim_state(row: dict[str, Any]) -> bool | None:
    """The row's ``trim_feasible``: True, False, or None when unknown (or absent)."""
    value = row.get("trim_feasible")
    return value if isinstance(value, bool) else None


def pass_counts(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Runs, passes, pass rate and its Wilson interval of ``rows``."""
    n = len(rows)
    passed = sum(bool(r["passed"]) for r in rows)
    lo, hi = wilson_interval(passed, n)
    return {"runs": n, "passed": passed, "pass_rate": passed / n if n else None,
            "pass_rate_ci95": [lo, hi]}


def _feasibility(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """One law's pass rate over its trim-feasible draws, and the rest counted."""
    states = [trim_state(r) for r in rows]
    infeasible = [r for r, f in zip(rows, states, strict=True) if f is False]
    return {"trim_feasible": pass_counts([r for r, f in zip(rows, states, strict=True) if f]),
            "trim_infeasible": len(infeasible),
            "trim_infeasible_passed": sum(bool(r["passed"]) for r in infeasible),
            "trim_unknown": sum(f is None for f in states),
            "loss_of_control_feasible": sorted(
                r["index"] for r, f in zip(rows, states, strict=True)
                if f and LOSS_OF_CONTROL in str(r.get("reason", "")))}


_BINDING = re.compile(r"^(T|alpha|beta)\d .* at ([\w-]+),")  # Feasibility.text's form


def binding_kind(limit: str) -> str:
    """``beta at takeoff`` of a ``trim_limit`` (the actuator kind, the segment where it
    binds); the text itself when it has another form."""
    m = _BINDING.match(limit)
    return f"{m[1]} at {m[2]}" if m else limit


def trim_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The draws' feasibility: counts, every infeasible draw with what binds, and the
    infeasible draws grouped by the actuator kind and segment that bind."""
    draws = {r["index"]: r for r in sorted(rows, key=lambda r: r["index"])}
    states = {i: trim_state(r) for i, r in draws.items()}
    infeasible = [{"index": i, "trim_margin": r.get("trim_margin"),
                   "trim_limit": r.get("trim_limit")}
                  for i, r in draws.items() if states[i] is False]
    groups: dict[str, list[int]] = {}
    for d in infeasible:
        groups.setdefault(binding_kind(str(d["trim_limit"])), []).append(d["index"])
    return {"margins": {"tilt_margin_deg": TILT_MARGIN_DEG, "thrust_share": THRUST_SHARE,
                        "sample_step_s": SAMPLE_STEP_S,
                        "reference": "pose, velocity and acceleration"},
            "draws": len(draws), "feasible": sum(f is True for f in states.values()),
            "infeasible": len(infeasible), "unknown": sum(f is None for f in states.values()),
            "infeasible_by_limit": dict(sorted(groups.items(), key=lambda kv: -len(kv[1]))),
            "infeasible_draws": infeasible}


def law_summary(rows: list[dict[str, Any]], varied: list[str], limits: Limits,
                ) -> dict[str, Any]:
    """Pass rate, interval, percentiles and worst runs of one law's rows."""
    pos = np.array([r["rms_position_m"] for r in rows], dtype=float)
    worst = sorted(rows, key=lambda r: -acceptance_ratio(r, limits))[:WORST]
    return {
        **pass_counts(rows), "interval": "Wilson score, 95 %", **_feasibility(rows),
        "incomplete": sum(not r["completed"] for r in rows),
        "rms_position_m": _percentiles(pos),
        "rms_attitude_deg": _percentiles(np.array([r["rms_attitude_deg"] for r in rows],
                                                  dtype=float)),
        "max_position_m": _percentiles(np.array([r["max_position_m"] for r in rows],
                                                dtype=float)),
        "worst": [{"index": r["index"], "acceptance_ratio": acceptance_ratio(r, limits),
                   "rms_position_m": r["rms_position_m"],
                   "rms_attitude_deg": r["rms_attitude_deg"], "reason": r["reason"],
                   "trim_feasible": trim_state(r), **{k: r[k] for k in varied}}
                  for r in worst],
        "influence_on_pass_rate": influence(rows, varied),
    }


def paired(rows: list[dict[str, Any]], laws: list[str]) -> list[dict[str, Any]]:
    """For each pair of laws over the draws both flew: who has the smaller RMS position."""
    by = {law: {r["index"]: r["rms_position_m"] for r in rows if r["law"] == law}
          for law in laws}
    out = []
    for i, a in enumerate(laws):
        for b in laws[i + 1:]:
            common = sorted(set(by[a]) & set(by[b]))
            da = np.array([by[a][k] for k in common], dtype=float)
            db = np.array([by[b][k] for k in common], dtype=float)
            da, db = np.where(np.isfinite(da), da, np.inf), np.where(np.isfinite(db), db, np.inf)
            diff = da - db
            finite = diff[np.isfinite(diff)]
            out.append({"a": a, "b": b, "runs": len(common),
                        "a_better_share": float(np.mean(da < db)) if common else None,
                        "median_difference_m": float(np.median(finite)) if finite.size
                        else None})
    return out


def summarize(rows: list[dict[str, Any]], laws: list[str], varied: list[str], limits: Limits,
              ) -> dict[str, Any]:
    """The summary of a campaign's rows (``summary.json``)."""
    return {"acceptance": limits,
            "laws": {law: law_summary([r for r in rows if r["law"] == law], varied, limits)
                     for law in laws},
            "paired": paired(rows, laws) if len(laws) > 1 else [],
            "trim": trim_summary(rows),
            "adaptation": adaptation_summary(rows, laws)}
