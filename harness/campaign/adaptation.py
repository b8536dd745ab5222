"""The adaptive estimate against the disturbance it estimates, per run and over a campaign.

The adaptive law's rho_hat_j bounds (M^-1 d)_j, the disturbance's acceleration in channel j of
the controller's model (thesis (4.45): M^-1 d with the nominal M). A run knows the disturbance
the plant was given (``sim: disturbance:``), so it can say what that bound actually was:

* ``bound_<ch>``: max over the scored windows, while d(t) acts, of |(M^-1 d(t))_j|, with M the
  controller's (nominal) model at the scored attitude: body torque through the inertia and the
  Euler-rate map (:func:`autopilot.frames.body_rates_to_euler_rates`, sign-free in magnitude),
  force through the mass. Model error, drag and noise are not in it: with no injected
  disturbance it is 0 and the estimate shows what those alone cost;
* ``rho_hat_<ch>``: the estimate's mean over the last :data:`SETTLED_S` before d(t) stops (or
  before the scored windows end, when it does not stop in them): where it settled;
* ``rho_hat_after_<ch>``: its mean over the last :data:`AFTER_S` of the scored windows when
  d(t) stopped at least :data:`AFTER_S` before their end (NaN otherwise): where it fell to.

Channel names are the NED ones; magnitudes are the same in the thesis frame.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from autopilot.flight.step import FlightLog
from autopilot.frames import body_rates_to_euler_rates
from autopilot.mission.schema import Mission
from autopilot.vehicle.airframe import Airframe
from sitl.environment import Disturbance
from sitl.scenario import DisturbanceConfig

CHANNELS = ("roll", "pitch", "yaw", "north", "east", "down")
SETTLED_S = 3.0  # s, averaging window of the settled estimate
AFTER_S = 2.0  # s, averaging window of the estimate after the disturbance stopped
SAMPLE_S = 0.005  # s, grid on which the bound is searched
ADAPTATION_METRICS = tuple(f"{kind}_{ch}" for kind in ("bound", "rho_hat", "rho_hat_after")
                           for ch in CHANNELS)


def channel_acceleration(airframe: Airframe, attitude: tuple[float, float, float],
                         torque_frd: tuple[float, float, float],
                         force_ned: tuple[float, float, float]) -> tuple[float, ...]:
    """|M^-1 d| per channel: Euler-angle and position accelerations a wrench causes at rest.

    Parameters
    ----------
    airframe : Airframe
        The controller's model (mass [kg], principal inertia [kg m^2]).
    attitude : (roll, pitch, yaw)
        rad, NED/FRD.
    torque_frd : (3,)
        N m, body FRD.
    force_ned : (3,)
        N, NED.

    Returns
    -------
    tuple of 6 float
        rad/s^2 for roll, pitch, yaw, m/s^2 for north, east, down (magnitudes).
    """
    body = (torque_frd[0] / airframe.ixx, torque_frd[1] / airframe.iyy,
            torque_frd[2] / airframe.izz)
    euler = body_rates_to_euler_rates(attitude, body)  # q_r'' = J^-1 w' at zero rates (3.18)
    return tuple(abs(x) for x in (*euler, *(f / airframe.mass for f in force_ned)))


def _windows(mission: Mission, offset: float) -> list[tuple[float, float]]:
    """The scored windows in simulation time (mission time + ``offset``)."""
    return [(a + offset, b + offset) for a, b in mission.score_windows]


def disturbance_bound(airframe: Airframe, attitude: tuple[float, float, float],
                      config: DisturbanceConfig, windows: list[tuple[float, float]],
                      ) -> tuple[float, ...]:
    """Max of :func:`channel_acceleration` of d(t) while it acts inside ``windows``.

    ``windows`` are (start, end) pairs of simulation time [s]; d(t) is sampled every
    :data:`SAMPLE_S` (a 1 rad/s sinusoid's peak is then found to 1e-5 relative).
    """
    disturbance = Disturbance(config)
    best = np.zeros(6)
    for a, b in windows:
        lo, hi = max(a, config.start_s), min(b, config.stop_s)
        for t in np.arange(lo, hi, SAMPLE_S):
            best = np.maximum(best, channel_acceleration(airframe, attitude,
                                                         *disturbance.wrench(float(t))))
    return tuple(float(x) for x in best)


def adaptation_metrics(mission: Mission, log: FlightLog, config: DisturbanceConfig,
                       ) -> dict[str, float]:
    """The ``bound_*``, ``rho_hat_*`` and ``rho_hat_after_*`` columns of one run."""
    nan = dict.fromkeys(ADAPTATION_METRICS, math.nan)
    if not log.t or not log.rho_channels or len(log.rho_channels[-1]) != 6:
        return nan  # not the per-channel adaptive law, or nothing flown
    stamp = np.asarray(log.stamp)
    offset = float(stamp[0] - log.t[0])
    windows = _windows(mission, offset)
    scored = np.zeros(len(stamp), dtype=bool)
    for a, b in windows:
        scored |= (stamp >= a) & (stamp <= b)
    if not scored.any():
        return nan
    roll, pitch, yaw = (float(x) for x in np.mean(np.asarray(log.ref_attitude)[scored], axis=0))
    bound = disturbance_bound(mission.airframe, (roll, pitch, yaw), config, windows)
    rho = np.asarray(log.rho_channels, dtype=float)
    end = float(stamp[scored][-1])
    stops = config.stop_s <= end
    settle_end = config.stop_s if stops else end
    settled = scored & (stamp <= settle_end) & (stamp > settle_end - SETTLED_S)
    after = scored & (stamp > end - AFTER_S)
    out = dict(zip(ADAPTATION_METRICS[:6], bound, strict=True))
    out.update(zip(ADAPTATION_METRICS[6:12],
                   (rho[settled].mean(axis=0) if settled.any() else [math.nan] * 6),
                   strict=True))
    fell = stops and config.stop_s <= end - AFTER_S
    out.update(zip(ADAPTATION_METRICS[12:],
                   (rho[after].mean(axis=0) if fell else [math.nan] * 6),
                   strict=True))
    return {k: float(v) for k, v in out.items()}


def has_estimate_and_bound(row: dict[str, Any]) -> bool:
    """The row flew the per-channel estimate against an injected disturbance."""
    return math.isfinite(row.get("rho_hat_roll", math.nan)) and \
        any(row.get(f"bound_{ch}", 0.0) > 0.0 for ch in CHANNELS)


def adaptation_summary(rows: list[dict[str, Any]], laws: list[str],
                       min_bound: float = 0.05) -> dict[str, Any]:
    """Per law, disturbance kind and channel: rho_hat / bound and rho_hat_after / rho_hat.

    Percentiles (10, 50, 90) over runs whose bound on the channel is at least ``min_bound``
    [rad/s^2 or m/s^2] (below it the model error and noise, not the disturbance, set the
    estimate). The kind is ``constant`` or ``sinusoid`` by the run's
    ``disturbance_frequency_rad_s`` when the campaign varies it, else ``all``. Laws without
    the per-channel estimate are left out.
    """
    out: dict[str, Any] = {}
    for law in laws:
        mine = [r for r in rows if r["law"] == law
                and math.isfinite(r.get("rho_hat_roll", math.nan))]
        kinds: dict[str, list[dict[str, Any]]] = {}
        for r in mine:
            kinds.setdefault(_kind(r), []).append(r)
        if kinds:
            out[law] = {kind: {ch: _channel(group, ch, min_bound) for ch in CHANNELS}
                        for kind, group in sorted(kinds.items())}
    return out


def _kind(row: dict[str, Any]) -> str:
    w = row.get("disturbance_frequency_rad_s")
    if w is None or not np.isfinite(w):
        return "all"
    return "constant" if w == 0.0 else "sinusoid"


def _channel(rows: list[dict[str, Any]], ch: str, min_bound: float) -> dict[str, Any]:
    b = np.array([r[f"bound_{ch}"] for r in rows], dtype=float)
    rho = np.array([r[f"rho_hat_{ch}"] for r in rows], dtype=float)
    after = np.array([r[f"rho_hat_after_{ch}"] for r in rows], dtype=float)
    use = b >= min_bound
    return {"runs": int(use.sum()),
            "settled_over_bound": _p3(rho[use] / b[use]),
            "after_over_settled": _p3(after[use] / rho[use])}


def _p3(x: np.ndarray) -> list[float | None]:
    """10th, 50th and 90th percentiles of the finite values (None without any)."""
    x = x[np.isfinite(x)]
    return [float(v) for v in np.percentile(x, (10, 50, 90))] if x.size else [None] * 3
