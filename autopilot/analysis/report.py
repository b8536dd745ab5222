"""Flight reports: metrics JSON and thesis-style PNG plots (``dualduct report``).

A report reads the log (:mod:`autopilot.logs`), re-runs the controller in shadow mode on it
(:mod:`autopilot.analysis.replay`: this gives the tracking error exactly as the controller
computed it, the allocation's saturation flag and the adaptive estimate) and measures:

* tracking: RMS and max position/attitude error over the mission's scored windows (after each
  transition), by :func:`autopilot.flight.metrics.tracking_metrics`, the same function that writes
  ``summary.json``; for a log of our own run the numbers are the summary's;
* settling: per scored segment, the time from its start until the error stays inside a band;
* actuators: share of steps at a range limit (per channel and any), control effort, the share
  of steps whose commanded tilt rate exceeds the slew rate (rate saturation) and, from the
  SITL's servo feedback, how well the tilts follow (:mod:`~autopilot.analysis.tilt_tracking`:
  RMS and max commanded - achieved, share of intervals a servo moved at its slew rate);
* rho_hat: the logged adaptive estimate and the replayed one;
* position age: how old the position of each step's state was (our ``pos_age``);
* loop timing: command latency (state receive -> command send) and jitter from the log's
  record times;
* the shadow comparison of replayed and logged commands.

Plots: attitude and position vs reference, tilts, commanded tilt rates, commanded against
achieved tilts (when the log has servo feedback), thrusts, 3-D path, rho_hat, saturation and,
when the log has timed commands, the latency histogram.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.analysis.replay import (
    CONTROL_NAMES,
    ShadowRun,
    compare_commands,
    latencies_us,
    loop_timing,
    shadow,
)
from autopilot.analysis.results import json_safe
from autopilot.analysis.tilt_tracking import (
    TiltTracking,
    no_feedback_note,
    servo_tracking_metrics,
    slew_rates_deg_s,
    tilt_tracking,
)
from autopilot.flight.metrics import TILTS, tilt_rates, tracking_metrics
from autopilot.mission.schema import Mission
from autopilot.vehicle.actuators import N_CONTROLS, denormalize
from autopilot.vehicle.airframe import Airframe

SETTLE_POSITION_M = 0.02  # m, settling band of the position error norm (the 2 cm acceptance)
SETTLE_ATTITUDE_DEG = 1.0  # deg, settling band of the attitude error norm
_LIMIT_EPS = 1e-6  # normalised distance from a range end that counts as "at the limit"
PLOTS = ("attitude", "position", "tilts", "tilt_rates", "tilt_tracking", "thrust", "path3d",
         "rho_hat", "saturation", "latency")


def _errors_deg_m(run: ShadowRun) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mission time, position error norm [m] and attitude error norm [deg] per step."""
    e = np.asarray(run.log.error, dtype=float).reshape(-1, 6)
    return (np.asarray(run.log.t), np.linalg.norm(e[:, 3:], axis=1),
            np.degrees(np.linalg.norm(e[:, :3], axis=1)))


def settling_times(run: ShadowRun, position_band_m: float = SETTLE_POSITION_M,
                   attitude_band_deg: float = SETTLE_ATTITUDE_DEG) -> list[dict[str, Any]]:
    """Per scored window: time from the segment's start until the error stays in its band.

    Parameters
    ----------
    run : ShadowRun
    position_band_m, attitude_band_deg : float
        Bands of the error norms.

    Returns
    -------
    list of dict
        ``segment_start_s``, ``window`` and ``position_s`` / ``attitude_s`` (None when the
        error is outside the band at the window's end).
    """
    t, pos, att = _errors_deg_m(run)
    starts = run.mission.trajectory.starts
    out = []
    for a, b in run.mission.score_windows:
        seg_start = max([s for s in starts if s <= a + 1e-9], default=a)
        sel = (t >= seg_start) & (t <= b)
        entry: dict[str, Any] = {"segment_start_s": seg_start, "window": [a, b]}
        for key, err, band in (("position_s", pos, position_band_m),
                               ("attitude_s", att, attitude_band_deg)):
            ts, es = t[sel], err[sel]
            if not len(ts) or es[-1] > band:
                entry[key] = None
                continue
            outside = np.flatnonzero(es > band)
            entry[key] = float((ts[outside[-1] + 1] if len(outside) else ts[0]) - seg_start)
        entry["position_band_m"] = position_band_m
        entry["attitude_band_deg"] = attitude_band_deg
        out.append(entry)
    return out


def _flown_controls(run: ShadowRun) -> tuple[np.ndarray, str]:
    """Normalised commands per replayed step: the logged ones where logged, else the shadow's."""
    replayed = np.asarray(run.log.controls, dtype=float).reshape(-1, N_CONTROLS)
    cmds = run.data.commands
    if cmds is None or not len(cmds):
        return replayed, "shadow"
    pos = {int(k): i for i, k in enumerate(cmds.key)}
    rows = [cmds.controls[pos[int(k)]] if int(k) in pos else replayed[n]
            for n, k in enumerate(run.keys)]
    return np.asarray(rows).reshape(-1, N_CONTROLS), "logged"


def limit_mask(controls: np.ndarray) -> np.ndarray:
    """(N, 6) True where a normalised command sits at its range limit; steps with both fans
    idle (on the ground, before take-off or after landing) are not saturation."""
    lo = np.array([0.0, 0.0, -1.0, -1.0, -1.0, -1.0])
    mask = (controls <= lo + _LIMIT_EPS) | (controls >= 1.0 - _LIMIT_EPS)
    mask[(controls[:, 0] <= _LIMIT_EPS) & (controls[:, 1] <= _LIMIT_EPS)] = False
    return mask


def actuator_metrics(run: ShadowRun) -> dict[str, Any]:
    """Share of steps at a range limit and control effort of the flown (or shadow) commands."""
    controls, source = _flown_controls(run)
    t = np.asarray(run.log.t)
    at_limit = limit_mask(controls)
    airframe = run.mission.airframe
    phys = [denormalize(tuple(c), airframe) for c in controls]
    thrust = np.array([p.thrust for p in phys]).reshape(-1, 2)
    alpha = np.array([p.alpha for p in phys]).reshape(-1, 2)
    beta = np.array([p.beta for p in phys]).reshape(-1, 2)
    out: dict[str, Any] = {
        "source": source,
        "at_limit_share": float(at_limit.any(axis=1).mean()) if len(t) else 0.0,
        "at_limit_share_per_channel": dict(zip(CONTROL_NAMES, (float(x) for x in
                                                               at_limit.mean(axis=0)),
                                               strict=True)) if len(t) else {},
        "mean_thrust_n": [float(x) for x in thrust.mean(axis=0)] if len(t) else [0.0, 0.0],
        "peak_thrust_n": float(thrust.max()) if len(t) else 0.0,
    }
    if len(t) > 1:
        dt = np.diff(t)
        total = thrust.sum(axis=1)
        out["thrust_impulse_n_s"] = float(np.sum(0.5 * (total[1:] + total[:-1]) * dt))
        ok = dt > 0
        for name, data in (("alpha", alpha), ("beta", beta)):
            rate = np.degrees(np.diff(data, axis=0)[ok] / dt[ok, None])
            out[f"rms_{name}_rate_deg_s"] = float(np.sqrt(np.mean(rate ** 2))) if len(rate) \
                else 0.0
        out.update(_rate_saturation(controls, t, airframe))
    out["tilt_tracking"] = _tilt_tracking_metrics(run)
    return out


def _tracking_of(run: ShadowRun) -> TiltTracking | None:
    """The run's commanded and achieved tilts on mission time (None: no servo feedback)."""
    return tilt_tracking(run.data, run.mission.airframe, run.t0)


def _tilt_tracking_metrics(run: ShadowRun) -> dict[str, Any]:
    """How well the tilt servos follow, or a note why the log cannot tell."""
    tracking = _tracking_of(run)
    if tracking is None:
        return {"note": no_feedback_note(run.data)}
    dt = np.diff(np.asarray(run.log.t))
    period = float(np.median(dt[dt > 0])) if np.any(dt > 0) else None
    return {"source": "servo feedback (ACTUATOR_OUTPUT_STATUS)",
            **servo_tracking_metrics(tracking, slew_rates_deg_s(run.mission.airframe), period)}


def _rate_saturation(controls: np.ndarray, t: np.ndarray, airframe: Airframe) -> dict[str, Any]:
    """What the commanded tilts ask of their servos, airborne: the 99th percentile of each
    commanded rate and the share of steps in which some tilt is asked to move faster than its
    slew rate (the servo then lags its command: rate saturation, next to range saturation)."""
    airborne = ~((controls[:, 0] <= _LIMIT_EPS) & (controls[:, 1] <= _LIMIT_EPS))
    rates = np.abs(tilt_rates(controls, t, airframe))
    keep = airborne[1:] & airborne[:-1] & np.all(np.isfinite(rates), axis=1)
    if not keep.any():
        return {}
    slew = np.degrees([airframe.alpha.rate, airframe.alpha.rate, airframe.beta.rate,
                       airframe.beta.rate])
    r = rates[keep]
    over = r > slew * (1.0 + _LIMIT_EPS)
    return {"tilt_rate_p99_deg_s": dict(zip(TILTS, (float(x) for x in
                                                    np.percentile(r, 99, axis=0)), strict=True)),
            "rate_limited_share": float(over.any(axis=1).mean()),
            "rate_limited_share_per_tilt": dict(zip(TILTS, (float(x) for x in over.mean(axis=0)),
                                                    strict=True))}


RHO_CHANNELS = ("roll", "pitch", "yaw", "north", "east", "down")  # thesis order, NED names
_CHANNEL_STYLES = ("C2-", "C3-", "C4-", "C5-", "C6-", "C8-")  # apart from logged and replayed


def _rho_channels(run: ShadowRun) -> dict[str, np.ndarray] | None:
    """The replayed per-channel estimate by channel name, or None (scalar or no adaptive law)."""
    rows = run.log.rho_channels
    if not rows or any(len(r) != 6 for r in rows):
        return None
    a = np.asarray(rows, dtype=float)
    return {k: a[:, j] for j, k in enumerate(RHO_CHANNELS)}


def rho_hat_metrics(run: ShadowRun) -> dict[str, Any]:
    """The logged (NAMED_VALUE_FLOAT) and the replayed adaptive estimate."""
    shadow_rho = np.asarray(run.log.rho_hat)
    out: dict[str, Any] = {"replayed_final": float(shadow_rho[-1]) if len(shadow_rho) else None,
                           "replayed_max": float(shadow_rho.max()) if len(shadow_rho) else None}
    channels = _rho_channels(run)
    if channels is not None:
        out["replayed_final_per_channel"] = {k: float(v[-1]) for k, v in channels.items()}
    logged = run.data.named.get("rho_hat")
    if logged is not None and len(logged[1]):
        out.update(logged_final=float(logged[1][-1]), logged_max=float(logged[1].max()),
                   logged_samples=len(logged[1]))
    return out


def position_age_metrics(run: ShadowRun) -> dict[str, Any] | None:
    """Age of the position each control step's state was made with (our NAMED_VALUE_FLOAT
    ``pos_age``: attitude stamp - position stamp, :mod:`autopilot.link.state_input`), or None
    for a log without it."""
    logged = run.data.named.get("pos_age")
    if logged is None or not len(logged[1]):
        return None
    ms = np.asarray(logged[1]) * 1000.0
    return {"samples": len(ms), "median_ms": float(np.median(ms)),
            "p99_ms": float(np.percentile(np.abs(ms), 99)), "max_abs_ms": float(np.abs(ms).max())}


def report_metrics(run: ShadowRun) -> dict[str, Any]:
    """Every report number of a shadow run, JSON-ready."""
    return {
        "log": run.data.summary(),
        "reference": run.reference, "reference_reason": run.reason,
        "mission": run.mission.name,
        "mission_file": run.mission.source, "law": run.mission.controller.law,
        "notes": run.notes,
        "tracking": tracking_metrics(run.mission, run.log),
        "settling": settling_times(run),
        "actuators": actuator_metrics(run),
        "rho_hat": rho_hat_metrics(run),
        "position_age": position_age_metrics(run),
        "timing": loop_timing(run.data),
        "shadow": compare_commands(run),
    }


def write_plots(run: ShadowRun, out_dir: Path) -> list[str]:
    """Write the report's PNG figures into ``out_dir``; returns the file names."""
    from autopilot.analysis import plots

    out_dir.mkdir(parents=True, exist_ok=True)
    t = np.asarray(run.log.t)
    att = np.asarray(run.log.attitude).reshape(-1, 3)
    ref_att = np.asarray(run.log.ref_attitude).reshape(-1, 3)
    pos = np.asarray(run.log.position).reshape(-1, 3)
    ref_pos = np.asarray(run.log.ref_position).reshape(-1, 3)
    name = f"{run.data.path.name}, {run.mission.name}"
    controls, source = _flown_controls(run)
    airframe = run.mission.airframe
    phys = [denormalize(tuple(c), airframe) for c in controls]
    thrust = np.array([p.thrust for p in phys]).reshape(-1, 2)
    alpha = np.array([p.alpha for p in phys]).reshape(-1, 2)
    beta = np.array([p.beta for p in phys]).reshape(-1, 2)
    unwrap_att = np.degrees(np.unwrap(att, axis=0))
    unwrap_ref = np.degrees(np.unwrap(ref_att, axis=0))
    figures = {
        "attitude": plots.tracking_figure(t, unwrap_att, unwrap_ref, plots.ANGLE_NAMES, "deg",
                                          f"attitude, {name}"),
        "position": plots.tracking_figure(t, pos, ref_pos, plots.AXIS_NAMES, "m",
                                          f"position, {name}"),
        "tilts": plots.tilt_figure(
            t, alpha, beta,
            ((np.degrees(airframe.alpha.minimum), np.degrees(airframe.alpha.maximum)),
             (np.degrees(airframe.beta.minimum), np.degrees(airframe.beta.maximum))),
            f"duct tilts ({source}), {name}"),
        "tilt_rates": _tilt_rate_figure(t, controls, airframe, f"{source}, {name}"),
        "tilt_tracking": _tilt_tracking_figure(run, name),
        "thrust": plots.thrust_figure(t, thrust, airframe.thrust.maximum,
                                      f"thrusts ({source}), {name}"),
        "path3d": plots.path_figure(pos, ref_pos, f"path, {name}"),
    }
    rho = {"replayed": np.asarray(run.log.rho_hat)}
    logged = run.data.named.get("rho_hat")
    if logged is not None and len(logged[1]):
        keys = {int(k): v for k, v in zip(logged[0], logged[1], strict=True)}
        if all(int(k) in keys for k in run.keys):
            rho = {"logged": np.array([keys[int(k)] for k in run.keys]), **rho}
    styles = ("b-", "r--")[:len(rho)] + _CHANNEL_STYLES  # logged and/or replayed first
    channels = _rho_channels(run)
    if channels is not None:  # the per-channel law: each channel's estimate, replayed
        rho = {**rho, **{f"replayed {k}": v for k, v in channels.items()}}
    figures["rho_hat"] = plots.series_figure(t, rho, "rho_hat", f"adaptive estimate, {name}",
                                             styles)
    at_limit = limit_mask(controls)
    figures["saturation"] = plots.saturation_figure(
        t, at_limit, np.asarray(run.log.saturated, dtype=bool), CONTROL_NAMES,
        f"saturation ({source} commands), {name}")
    lat = latencies_us(run.data)
    if len(lat) > 1:
        figures["latency"] = plots.histogram_figure(
            lat, "command latency, state received -> command sent [us]",
            f"loop timing, {run.data.path.name}")
    written = []
    for key, fig in figures.items():
        if fig is None:  # a plot the log has no data for (its note is in the metrics)
            continue
        plots.save(fig, out_dir / f"{key}.png")
        written.append(f"{key}.png")
    return written


def _tilt_rate_figure(t: np.ndarray, controls: np.ndarray, airframe: Airframe,
                      title: str) -> Any:
    """The fastest commanded tilt rate of each step against the servos' slew rate."""
    from autopilot.analysis import plots

    rates = np.abs(tilt_rates(controls, t, airframe))
    mid = 0.5 * (t[1:] + t[:-1]) if len(t) > 1 else t
    slew = np.degrees(min(airframe.alpha.rate, airframe.beta.rate))
    return plots.series_figure(
        mid, {"beta (max of both)": np.nanmax(rates[:, 2:], axis=1, initial=0.0),
              "slew rate": np.full(len(mid), slew),
              "alpha (max of both)": np.nanmax(rates[:, :2], axis=1, initial=0.0)},
        "commanded rate [deg/s]", f"tilt rates ({title})")


def _tilt_tracking_figure(run: ShadowRun, name: str) -> Any:
    """Commanded against achieved tilts, None without servo feedback."""
    from autopilot.analysis import plots

    tracking = _tracking_of(run)
    if tracking is None:
        return None
    af = run.mission.airframe
    alpha = (np.degrees(af.alpha.minimum), np.degrees(af.alpha.maximum))
    beta = (np.degrees(af.beta.minimum), np.degrees(af.beta.maximum))
    return plots.tilt_tracking_figure(tracking.t, tracking.commanded, tracking.achieved,
                                      (alpha, alpha, beta, beta),
                                      f"commanded vs achieved tilts, {name}")


def build_report(log_path: str | Path, out_dir: str | Path | None = None,
                 mission: str | Path | Mission | None = None,
                 reference: str = "auto") -> dict[str, Any]:
    """Metrics (and, with ``out_dir``, ``report.json`` and plots) of one log.

    Parameters
    ----------
    log_path : str or Path
        ``.tlog``, ``.bin`` or ``.ulg``.
    out_dir : str or Path, optional
        Folder for ``report.json`` and the PNG plots; nothing is written when omitted.
    mission : str, Path or Mission, optional
        Default: the mission named by ``summary.json`` beside the log, if any.
    reference : str
        See :func:`autopilot.analysis.replay.shadow`.

    Returns
    -------
    dict
        The report (``plots`` lists the files written).

    Raises
    ------
    LogError, ConfigError
        Unreadable or insufficient log, invalid mission.
    """
    run = shadow(log_path, mission, reference)
    report = report_metrics(run)
    report["plots"] = []
    if out_dir is not None:
        out = Path(out_dir)
        report["plots"] = write_plots(run, out)
        (out / "report.json").write_text(json.dumps(json_safe(report), indent=2) + "\n")
    return report


def write_report(log_path: str | Path, out_dir: str | Path,
                 mission: str | Path | Mission | None = None) -> dict[str, Any]:
    """Write ``report.json`` and the plots of a run's log into ``out_dir`` (for ``dualduct sim``).

    Parameters
    ----------
    log_path : str or Path
        The run's ``autopilot.tlog``.
    out_dir : str or Path
        The run folder (plots go into it, next to ``summary.json``).
    mission : str, Path or Mission, optional
        The mission flown (default: the one ``summary.json`` names).

    Returns
    -------
    dict
        The report.
    """
    return build_report(log_path, out_dir, mission)




