"""Commanded against achieved duct tilts: how well the tilt servos follow their commands.

The achieved tilts come from the flight controller's servo feedback
(:class:`~autopilot.logs.series.ServoFeedbackSeries`): the SITL's ACTUATOR_OUTPUT_STATUS holds,
in one message, the command being applied and the actual actuator states, so each sample
pairs the two exactly. In lockstep a sample at time t carries the command answering the state
of t - P (applied over the period P) and the servo's position at t: its gap is what one period
left of that command. Real flight controllers log their commanded outputs only (ULog
``actuator_outputs``, DataFlash RCOU, PX4's ACTUATOR_OUTPUT_STATUS), never servo feedback:
their reports omit this with a note (:func:`no_feedback_note`).

Metrics over airborne samples (some fan commanded, as :func:`autopilot.analysis.report.
limit_mask` counts): per tilt the RMS and max of commanded - achieved [deg], and the share of
sample intervals in which the servo was rate-limited, i.e. its achieved tilt moved at its
slew rate throughout the interval (within :data:`AT_SLEW_TOLERANCE`). Sampled more sparsely
than the servo reaches a commanded change at its slew rate, that share undercounts: the
metrics say so (``note``) when the feedback is sparser than the control steps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from autopilot.flight.metrics import TILTS, commanded_tilts
from autopilot.logs.series import FlightData
from autopilot.vehicle.airframe import Airframe

AT_SLEW_TOLERANCE = 0.01  # share of slew rate x interval a move may fall short and count
_IDLE = 1e-6  # normalised thrust of an idle fan (both idle: on the ground)
_SPARSE = 1.5  # feedback interval over the control period beyond which it is called sparse


@dataclass
class TiltTracking:
    """Commanded and achieved tilts per servo feedback sample."""

    t: np.ndarray  # s, mission time
    commanded: np.ndarray  # (N, 4) deg, alpha1, alpha2, beta1, beta2 being applied
    achieved: np.ndarray  # (N, 4) deg, the servos' actual positions
    airborne: np.ndarray  # (N,) bool, some fan commanded

    def __len__(self) -> int:
        return len(self.t)


def tilt_tracking(data: FlightData, airframe: Airframe, t0: float) -> TiltTracking | None:
    """The log's commanded and achieved tilts, or None without servo feedback.

    Parameters
    ----------
    data : FlightData
        The log read.
    airframe : Airframe
        The tilt ranges the applied commands are normalised to.
    t0 : float
        Vehicle time [s] of mission time 0.
    """
    fb = data.servo_feedback
    if fb is None or not len(fb):
        return None
    return TiltTracking(fb.t - t0, np.degrees(commanded_tilts(fb.applied, airframe)),
                        np.degrees(fb.actual[:, 2:6]),
                        ~((fb.applied[:, 0] <= _IDLE) & (fb.applied[:, 1] <= _IDLE)))


_KIND_NAMES = {"tlog": "tlog", "dataflash": "DataFlash log", "ulog": "ULog"}


def no_feedback_note(data: FlightData) -> str:
    """Why a log has no commanded-against-achieved tilts."""
    kind = _KIND_NAMES.get(data.kind, data.kind)
    other = (f"; its {data.counts['ACTUATOR_OUTPUT_STATUS']} ACTUATOR_OUTPUT_STATUS are the "
             "firmware's commanded outputs" if data.counts.get("ACTUATOR_OUTPUT_STATUS") else "")
    return (f"no servo feedback in this {kind}{other}: the achieved tilts come only from the "
            "SITL's ACTUATOR_OUTPUT_STATUS (dualduct sim asks for it at the control rate); real "
            "flight controllers log their commanded outputs, not the servos' positions")


def slew_rates_deg_s(airframe: Airframe) -> np.ndarray:
    """Slew rate [deg/s] of each tilt servo in :data:`~autopilot.flight.metrics.TILTS` order."""
    return np.degrees([airframe.alpha.rate, airframe.alpha.rate, airframe.beta.rate,
                       airframe.beta.rate])


def at_slew(tracking: TiltTracking, slew_deg_s: np.ndarray) -> np.ndarray:
    """(N-1, 4) True where a servo moved at its slew rate over a whole sample interval between
    airborne samples (False elsewhere, also for an unlimited slew rate)."""
    dt = np.diff(tracking.t)
    moved = np.abs(np.diff(tracking.achieved, axis=0))
    both = tracking.airborne[1:] & tracking.airborne[:-1] & (dt > 0)
    return both[:, None] & (moved >= (1.0 - AT_SLEW_TOLERANCE) * slew_deg_s * dt[:, None])


def _per_tilt(values: np.ndarray) -> dict[str, float]:
    return dict(zip(TILTS, (float(x) for x in values), strict=True))


def servo_tracking_metrics(tracking: TiltTracking, slew_deg_s: np.ndarray,
                           control_period_s: float | None = None) -> dict[str, Any]:
    """How well the servos follow: errors and rate-limited shares (module docstring).

    Parameters
    ----------
    tracking : TiltTracking
    slew_deg_s : (4,) array
        Slew rate [deg/s] of each tilt servo (:func:`slew_rates_deg_s`).
    control_period_s : float, optional
        The control steps' period [s]; feedback sparser than it is noted.

    Returns
    -------
    dict
        ``samples`` (airborne), ``feedback_rate_hz``, ``error_rms_deg`` and ``error_max_deg``
        (of commanded - achieved) and ``servo_rate_limited_share_per_tilt`` per tilt,
        ``servo_rate_limited_share`` (some tilt), or only a ``note`` without airborne samples.
    """
    air = tracking.airborne
    if air.sum() < 2:
        return {"note": "the servo feedback has fewer than two airborne samples"}
    err = tracking.commanded[air] - tracking.achieved[air]
    dt = np.diff(tracking.t)
    period = float(np.median(dt[dt > 0])) if np.any(dt > 0) else float("nan")
    limited = at_slew(tracking, slew_deg_s)
    intervals = int((air[1:] & air[:-1] & (dt > 0)).sum())
    out: dict[str, Any] = {
        "samples": int(air.sum()),
        "feedback_rate_hz": 1.0 / period,
        "error_rms_deg": _per_tilt(np.sqrt(np.mean(err ** 2, axis=0))),
        "error_max_deg": _per_tilt(np.abs(err).max(axis=0)),
        "servo_rate_limited_share": float(limited.any(axis=1).sum() / max(intervals, 1)),
        "servo_rate_limited_share_per_tilt": _per_tilt(limited.sum(axis=0) / max(intervals, 1)),
        "slew_rate_deg_s": _per_tilt(slew_deg_s),
    }
    if control_period_s and period > _SPARSE * control_period_s:
        out["note"] = (f"servo feedback every {period * 1e3:.0f} ms, sparser than the "
                       f"{control_period_s * 1e3:.0f} ms control steps: slew-limited intervals "
                       "are undercounted")
    return out
