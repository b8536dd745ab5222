"""Tracking metrics over a mission's scored windows and the acceptance verdict.

The same functions score a live flight (``summary.json``), a shadow replay and a report, so
the three agree to the last digit.

Besides the tracking errors the verdict checks what the commands ask of the tilt servos: the
rate of each commanded tilt between control steps, whose 99th percentile must stay within the
servo's slew rate and whose RMS within a quarter of it by default, so a mission cannot pass
on a servo that buzzes and relies on its own rate limit as a filter.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from autopilot.flight.step import FlightLog
from autopilot.mission.schema import Mission
from autopilot.vehicle.actuators import denormalize
from autopilot.vehicle.airframe import Airframe

TILTS = ("alpha1", "alpha2", "beta1", "beta2")


def commanded_tilts(controls: np.ndarray, airframe: Airframe) -> np.ndarray:
    """Tilts [rad] of normalised commands, (N, 4) in :data:`TILTS` order.

    Parameters
    ----------
    controls : (N, 6) array
        Normalised commands [T1, T2, alpha1, alpha2, beta1, beta2].
    airframe : Airframe
        The tilt ranges the commands are normalised to.
    """
    return np.array([[*c.alpha, *c.beta] for c in
                     (denormalize(tuple(row), airframe) for row in controls)]).reshape(-1, 4)


def tilt_rates(controls: np.ndarray, t: np.ndarray, airframe: Airframe) -> np.ndarray:
    """Commanded tilt rates [deg/s] between consecutive steps, (N-1, 4) in :data:`TILTS` order.

    Parameters
    ----------
    controls : (N, 6) array
        Normalised commands as sent.
    t : (N,) array
        Their times [s]; steps of zero or negative length give NaN.
    airframe : Airframe
        The tilt ranges the commands are normalised to.
    """
    tilts = commanded_tilts(controls, airframe)
    dt = np.diff(t)
    with np.errstate(divide="ignore", invalid="ignore"):
        rates = np.degrees(np.diff(tilts, axis=0) / dt[:, None])
    rates[dt <= 0] = np.nan
    return rates


def _tilt_rate_metrics(mission: Mission, log: FlightLog, t: np.ndarray,
                       sel: np.ndarray) -> dict[str, Any]:
    """p99 and RMS of each commanded tilt rate over steps whose both ends are scored."""
    controls = np.asarray(log.controls, dtype=float).reshape(-1, 6)
    rates = tilt_rates(controls, t, mission.airframe)
    both = sel[1:] & sel[:-1] & np.all(np.isfinite(rates), axis=1)
    if not both.any():
        return {}
    r = np.abs(rates[both])
    af = mission.airframe
    slew = np.degrees([af.alpha.rate, af.alpha.rate, af.beta.rate, af.beta.rate])
    p99 = np.percentile(r, 99, axis=0)
    rms = np.sqrt(np.mean(r ** 2, axis=0))
    return {
        "tilt_rate_p99_deg_s": dict(zip(TILTS, (float(x) for x in p99), strict=True)),
        "tilt_rate_rms_deg_s": dict(zip(TILTS, (float(x) for x in rms), strict=True)),
        "tilt_rate_p99_share": float(np.max(p99 / slew)),  # of the slew rate, worst tilt
        "tilt_rate_rms_share": float(np.max(rms / slew)),
    }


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
        # the estimate where it is scored, not after touchdown
        "final_rho_hat": float(np.asarray(log.rho_hat)[sel][-1]),
        "controller_step_median_us": float(np.median(log.step_time_us)),
        **_age_metrics(log, sel),
        **_tilt_rate_metrics(mission, log, t, sel),
    }


def _age_metrics(log: FlightLog, sel: np.ndarray) -> dict[str, Any]:
    """Median and largest state age [ms] where it is scored (VehicleState.age_s)."""
    scored = np.asarray(log.age_s, dtype=float)[sel] * 1e3
    return {"state_age_median_ms": float(np.median(scored)),
            "state_age_max_ms": float(scored.max())}


def acceptance_verdict(mission: Mission, metrics: dict) -> tuple[bool, list[str]]:
    """Compare metrics with the mission's acceptance; returns (passed, reasons for failure)."""
    acc = mission.acceptance
    if not metrics.get("samples"):
        return False, ["no scored samples (the flight ended before the scored segments)"]
    failures = []
    for key, limit in (("rms_position_m", acc.rms_position_m),
                       ("rms_attitude_deg", acc.rms_attitude_deg),
                       ("max_position_m", acc.max_position_m),
                       ("tilt_rate_p99_share", acc.tilt_rate_p99_share),
                       ("tilt_rate_rms_share", acc.tilt_rate_rms_share)):
        if metrics.get(key, 0.0) > limit:
            failures.append(f"{key} {metrics[key]:.4g} > {limit:g}")
    return not failures, failures
