"""Tracking metrics over a mission's scored windows and the acceptance verdict.

The same functions score a live flight (``summary.json``), a shadow replay and a report, so
the three agree to the last digit.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from autopilot.flight.step import FlightLog
from autopilot.mission.schema import Mission


def tracking_metrics(mission: Mission, log: FlightLog) -> dict[str, Any]:
    """RMS and max position/attitude error over the mission's scored windows."""
    if not log.t:
        return {"samples": 0}
    t = np.asarray(log.t)
    e = np.asarray(log.error)
    pos = np.linalg.norm(e[:, 3:], axis=1)
    att = np.degrees(np.linalg.norm(e[:, :3], axis=1))
    sel = np.zeros(len(t), dtype=bool)
    for a, b in mission.score_windows:
        sel |= (t >= a) & (t <= b)
    if not sel.any():
        return {"samples": 0}
    return {
        "samples": int(sel.sum()),
        "rms_position_m": float(np.sqrt(np.mean(pos[sel] ** 2))),
        "max_position_m": float(pos[sel].max()),
        "rms_attitude_deg": float(np.sqrt(np.mean(att[sel] ** 2))),
        "max_attitude_deg": float(att[sel].max()),
        "rms_attitude_axes_deg": [float(x) for x in
                                  np.degrees(np.sqrt(np.mean(e[sel, :3] ** 2, axis=0)))],
        "saturation_share": float(np.mean(np.asarray(log.saturated)[sel])),
        "final_rho_hat": float(log.rho_hat[-1]),
        "controller_step_median_us": float(np.median(log.step_time_us)),
    }


def acceptance_verdict(mission: Mission, metrics: dict) -> tuple[bool, list[str]]:
    """Compare metrics with the mission's acceptance; returns (passed, reasons for failure)."""
    acc = mission.acceptance
    if not metrics.get("samples"):
        return False, ["no scored samples (the flight ended before the scored segments)"]
    failures = []
    for key, limit in (("rms_position_m", acc.rms_position_m),
                       ("rms_attitude_deg", acc.rms_attitude_deg),
                       ("max_position_m", acc.max_position_m)):
        if metrics[key] > limit:
            failures.append(f"{key} {metrics[key]:.4g} > {limit:g}")
    return not failures, failures
