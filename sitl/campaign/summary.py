"""The campaign's summary: pass rate with its confidence interval, percentiles, worst runs.

Per law: the pass rate with the Wilson score interval (good at rates near 0 or 1, where the
normal approximation fails; Wilson 1927), percentiles of the RMS position and attitude errors,
and the worst runs by RMS position with their indices and parameters. With several laws, a
paired comparison: every law flew the same draws, so for each pair the share of runs where one
has the smaller RMS position error, and the median of the differences. The parameters' influence
is the absolute Spearman rank correlation of each varied parameter with the RMS position error.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import stats

PERCENTILES = (50, 90, 95, 99)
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


def influence(rows: list[dict[str, Any]], varied: list[str]) -> dict[str, float]:
    """|Spearman rho| of each varied parameter with the RMS position error (0 if undefined)."""
    err = np.array([r["rms_position_m"] for r in rows], dtype=float)
    err = np.where(np.isfinite(err), err, np.inf)  # an unscored run is the worst
    out = {}
    for name in varied:
        x = np.array([r[name] for r in rows], dtype=float)
        if len(rows) < 3 or np.ptp(x) == 0.0:
            out[name] = 0.0
            continue
        rho = stats.spearmanr(x, err).statistic
        out[name] = float(abs(rho)) if np.isfinite(rho) else 0.0
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def law_summary(rows: list[dict[str, Any]], varied: list[str]) -> dict[str, Any]:
    """Pass rate, interval, percentiles and worst runs of one law's rows."""
    n = len(rows)
    passed = sum(bool(r["passed"]) for r in rows)
    lo, hi = wilson_interval(passed, n)
    pos = np.array([r["rms_position_m"] for r in rows], dtype=float)
    worst = sorted(rows, key=lambda r: -(r["rms_position_m"] if math.isfinite(
        r["rms_position_m"]) else math.inf))[:WORST]
    return {
        "runs": n, "passed": passed, "pass_rate": passed / n if n else None,
        "pass_rate_ci95": [lo, hi], "interval": "Wilson score, 95 %",
        "incomplete": sum(not r["completed"] for r in rows),
        "rms_position_m": _percentiles(pos),
        "rms_attitude_deg": _percentiles(np.array([r["rms_attitude_deg"] for r in rows],
                                                  dtype=float)),
        "max_position_m": _percentiles(np.array([r["max_position_m"] for r in rows],
                                                dtype=float)),
        "worst": [{"index": r["index"], "rms_position_m": r["rms_position_m"],
                   "rms_attitude_deg": r["rms_attitude_deg"], "reason": r["reason"],
                   **{k: r[k] for k in varied}} for r in worst],
        "influence_on_rms_position": influence(rows, varied),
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


def summarize(rows: list[dict[str, Any]], laws: list[str], varied: list[str]) -> dict[str, Any]:
    """The summary of a campaign's rows (``summary.json``)."""
    return {"laws": {law: law_summary([r for r in rows if r["law"] == law], varied)
                     for law in laws},
            "paired": paired(rows, laws) if len(laws) > 1 else []}
