"""Shadow-mode replay of flight logs (``dualduct replay``).

Shadow mode re-runs the controller offline on a log's state stream and compares what it
commands with what was logged. Our own autopilot marks every control step (NAMED_VALUE_FLOAT
``q_norm`` with the state's ``time_boot_ms``), so exactly those states are replayed and mission
time 0 is the first of them, as in flight; for other logs every state is replayed from the
first one. The reference is, in this order of preference:

* ``mission``: a mission file (``--mission``, or the one named by ``summary.json`` next to the
  log): the same reference the flight used, placed where the flight started (the first
  replayed state is the one it armed on, :mod:`autopilot.mission.start`), so a log of our own
  run reproduces its commands (to 1e-9 after rounding to float32 as on the wire);
* ``log``: the logged POSITION_TARGET_LOCAL_NED / ATTITUDE_TARGET (float32 on the wire and
  without attitude accelerations, so commands agree only approximately);
* ``hold``: hold the first logged pose (foreign logs without targets).

The choice and its reason are stated (:attr:`ShadowRun.reason`). A mission whose reference
differs from the log's own targets (by more than :data:`SAME_REFERENCE_M` or
:data:`SAME_REFERENCE_DEG` at a replayed step) was not the one flown: it is refused with
:class:`~autopilot.logs.LogError` unless ``force``, and then noted.

Re-publishing a log to a ground station is :mod:`autopilot.tools.republish`.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.control.laws import ControllerConfig, make_controller
from autopilot.control.model import ControlModel
from autopilot.flight.metrics import tracking_metrics
from autopilot.flight.step import FlightLog, control_step
from autopilot.logs import FlightData, LogError, read_log
from autopilot.mission.references import Pose, Trajectory, hold
from autopilot.mission.schema import Acceptance, Mission, load_mission
from autopilot.mission.start import StartedTrajectory
from autopilot.types import Reference
from autopilot.vehicle.airframe import Airframe, load_airframe
from autopilot.wire.output_profiles import output_profile

REFERENCES = ("auto", "mission", "log", "hold")
MATCH_TOLERANCE = 1e-9  # largest |replayed - logged| wire value counted as a match
MAX_LATENCY_S = 1.0  # s, longest state-to-command latency taken as a loop latency
CONTROL_NAMES = ("T1", "T2", "alpha1", "alpha2", "beta1", "beta2")
SAME_REFERENCE_M = 0.05  # m: float32 targets round to ~1e-6 m, a step lost to damage shifts ~4 mm
SAME_REFERENCE_DEG = 1.0  # deg: another mission differs by metres or degrees


@dataclass
class ShadowRun:
    """The controller re-run on a log."""

    data: FlightData
    mission: Mission  # the mission flown, or a synthetic one (hold / log reference)
    reference: str  # "mission", "log" or "hold"
    notes: list[str]  # what was not found, what was forced
    index: np.ndarray  # indices of the replayed states in data.states
    t0: float  # s, vehicle time of mission time 0
    log: FlightLog  # per replayed step, as the flight records it
    q_norm: np.ndarray  # ||Q|| per step
    wall_s: float  # s, wall time of the controller re-run
    reason: str = ""  # why this reference

    @property
    def keys(self) -> np.ndarray:
        """time_boot_ms of the replayed states (-1 for logs without it)."""
        return self.data.states.key[self.index]


# -- setting up ----------------------------------------------------------------------------------

def find_mission(log_path: Path) -> tuple[Path | None, str]:
    """The mission file named by ``summary.json`` beside the log, and a note when not found."""
    summary_path = log_path.parent / "summary.json"
    if not summary_path.exists():
        return None, ""
    try:
        summary = json.loads(summary_path.read_text())
        name = summary.get("mission_file") or ""
        copy = summary.get("mission_copy") or ""
    except (OSError, ValueError, AttributeError):
        return None, f"{summary_path}: unreadable, mission not known"
    if copy and (log_path.parent / copy).is_file():
        return log_path.parent / copy, ""  # the copy taken when it flew
    if not name:
        return None, f"{summary_path}: names no mission file"
    p = Path(name)
    candidates = [p] if p.is_absolute() else [Path.cwd() / p, log_path.parent / p,
                                             *(d / p for d in log_path.resolve().parents)]
    for c in candidates:
        if c.is_file():
            return c, ""
    return None, f"mission file {name} named by {summary_path} not found"


def hold_mission(data: FlightData, airframe: Airframe | None = None,
                 controller: ControllerConfig | None = None) -> Mission:
    """A mission holding the log's first pose for the whole log, every step scored."""
    s = data.states
    pose = Pose(s.state(0).position, s.state(0).attitude)
    duration = max(data.duration, 1e-3)
    airframe = airframe or load_airframe("default")
    return Mission("hold-first-pose", "hold the first logged pose", str(data.path), airframe, 0,
                   pose, controller or ControllerConfig(), Trajectory([hold(pose, duration)]),
                   ("hold",), ((0.0, duration),), Acceptance(), {})


def replay_steps(data: FlightData) -> tuple[np.ndarray, float]:
    """Indices of the states the controller answers, and the vehicle time of mission t = 0."""
    s = data.states
    if data.step_keys is not None and len(data.step_keys):
        index = np.flatnonzero(np.isin(s.key, data.step_keys))
        if len(index):
            return index, float(s.t[index[0]])
    return np.arange(len(s)), float(s.t[0])


def flown_reference(mission: Mission, data: FlightData, index: np.ndarray) -> StartedTrajectory:
    """``mission``'s reference placed where the log's flight started: at the first replayed
    state, the one the flight armed on (mission time 0, :mod:`autopilot.mission.start`)."""
    first = data.states.state(int(index[0]))
    return mission.flown_from(Pose(first.position, first.attitude))


def reference_mismatch(data: FlightData, index: np.ndarray, t0: float,
                       mission: Mission) -> str | None:
    """How ``mission``'s reference (placed at the log's start) differs from the log's targets
    at the replayed states, or None when they agree (or the log holds no targets)."""
    tg = data.targets
    if tg is None or not len(tg) or not len(index):
        return None
    trajectory = flown_reference(mission, data, index)
    same_state = {int(k): j for j, k in enumerate(tg.key)}  # targets published for a state
    states = data.states
    worst_m = worst_deg = 0.0
    at = 0.0
    for i in index:
        j = same_state.get(int(states.key[i]))
        if j is None:
            continue
        ours = trajectory.update(float(states.t[i]) - t0)
        theirs = tg.reference(j)
        d_m = float(np.linalg.norm(np.subtract(ours.position, theirs.position)))
        d_att = (np.subtract(ours.attitude, theirs.attitude) + np.pi) % (2 * np.pi) - np.pi
        d_deg = float(np.degrees(np.max(np.abs(d_att))))
        if d_m > worst_m or d_deg > worst_deg:
            at = float(states.t[i]) - t0
        worst_m, worst_deg = max(worst_m, d_m), max(worst_deg, d_deg)
    if worst_m <= SAME_REFERENCE_M and worst_deg <= SAME_REFERENCE_DEG:
        return None
    return (f"the log's own reference differs from mission {mission.name!r} by up to "
            f"{worst_m:.3g} m / {worst_deg:.3g} deg (t = {at:.2f} s)")


def _log_reference(data: FlightData, index: np.ndarray) -> list[Reference]:
    """The logged target at each replayed state (same time_boot_ms, else the latest before)."""
    tg = data.targets
    assert tg is not None
    s = data.states
    pos = {int(k): i for i, k in enumerate(tg.key)}
    out = []
    for i in index:
        j = pos.get(int(s.key[i]))
        if j is None:
            j = max(0, int(np.searchsorted(tg.t, s.t[i], side="right")) - 1)
        out.append(tg.reference(j))
    return out


# -- the shadow run ------------------------------------------------------------------------------

def shadow(log: str | Path | FlightData, mission: str | Path | Mission | None = None,
           reference: str = "auto", force: bool = False) -> ShadowRun:
    """Re-run the controller on a log's state stream.

    Parameters
    ----------
    log : str, Path or FlightData
        The log (read with :func:`autopilot.logs.read_log`) or its data.
    mission : str, Path or Mission, optional
        Reference, controller and airframe; default: the mission of ``summary.json`` beside the
        log, if any.
    reference : {"auto", "mission", "log", "hold"}
        Where the reference comes from; ``auto`` prefers mission, then log targets, then hold.
    force : bool
        Replay against a mission whose reference differs from the log's targets.

    Returns
    -------
    ShadowRun

    Raises
    ------
    LogError
        Unreadable log, the reference asked for is not available, or the mission is not the
        one the log flew (without ``force``).
    ConfigError
        Invalid mission file.
    """
    if reference not in REFERENCES:
        raise ValueError(f"reference must be one of {', '.join(REFERENCES)}")
    notes: list[str] = []
    path = log.path if isinstance(log, FlightData) else Path(log)
    origin = "given (--mission)" if mission is not None else ""
    if mission is None and reference in ("auto", "mission"):
        found, note = find_mission(path)
        if note:
            notes.append(note)
        mission = found
        origin = f"named by {path.parent / 'summary.json'}" if found is not None else ""
    if isinstance(mission, (str, Path)):
        mission = load_mission(mission)
    data = log if isinstance(log, FlightData) else read_log(
        path, mission.airframe if mission is not None else None)
    if reference == "mission" and mission is None:
        raise LogError(f"{path}: no mission: pass --mission FILE (no summary.json names one)")
    if reference == "log" and data.targets is None:
        raise LogError(f"{path}: lacks reference targets: no POSITION_TARGET_LOCAL_NED")
    asked = reference
    if reference == "auto":
        reference = "mission" if mission is not None else "log" if data.targets is not None \
            else "hold"
    if reference == "mission" and mission is not None:
        flown = mission
    else:
        flown = hold_mission(data, mission.airframe if mission else None,
                             mission.controller if mission else None)
    index, t0 = replay_steps(data)
    reason = _reason(asked, reference, origin, mission is not None)
    if reference == "mission":
        differs = reference_mismatch(data, index, t0, flown)
        if differs and not force:
            raise LogError(f"{path}: {differs}: not the mission this log flew (--force "
                           "replays against it anyway)")
        if differs:
            notes.append(f"forced: {differs}")
    refs = _log_reference(data, index) if reference == "log" else None
    placed = flown_reference(flown, data, index) if len(index) else flown.trajectory
    airframe = flown.airframe
    controller = make_controller(flown.controller, ControlModel(airframe))
    out_log = FlightLog()
    q_norm = np.empty(len(index))
    states = data.states
    ages = _logged_ages(data)
    w_start = time.perf_counter()
    for n, i in enumerate(index):
        state = states.state(int(i))
        if ages:
            state = replace(state, age_s=ages.get(int(states.key[i]), 0.0))
        tm = state.t - t0
        ref = refs[n] if refs is not None else placed.update(tm)
        _, out, _ = control_step(controller, airframe, tm, state, ref, out_log)
        q_norm[n] = out.q_norm
    wall = time.perf_counter() - w_start
    return ShadowRun(data, flown, reference, notes, index, t0, out_log, q_norm, wall, reason)


def _logged_ages(data: FlightData) -> dict[int, float]:
    """Each step's measured state age [s] by time_boot_ms, from our own log's NAMED_VALUE_FLOAT
    ``age_us`` (empty for other logs: their states replay with age 0)."""
    logged = data.named.get("age_us")
    if logged is None:
        return {}
    keys, values = logged
    return {int(k): float(v) * 1e-6 for k, v in zip(keys, values, strict=True)}


def _reason(asked: str, chosen: str, origin: str, have_mission: bool) -> str:
    """Why the reference is what it is, in words."""
    if asked != "auto":
        return f"--reference {asked}"
    if chosen == "mission":
        return f"the mission {origin}" if origin else "the mission given"
    lack = "no mission given and no summary.json beside the log names one"
    if chosen == "log":
        return f"the log's own targets: {lack} (--mission FILE uses one)"
    return (f"hold the first logged pose: {lack}, and the log holds no targets" if not
            have_mission else "hold the first logged pose: the log holds no targets")


def compare_commands(run: ShadowRun, tolerance: float = MATCH_TOLERANCE) -> dict[str, Any]:
    """Replayed vs logged commands, step by step, on the wire and normalised."""
    cmds = run.data.commands
    if cmds is None or not len(cmds):
        return {"compared": 0, "note": "the log holds no actuator commands to compare"}
    pos = {int(k): i for i, k in enumerate(cmds.key)}
    pairs = [(n, pos[int(k)]) for n, k in enumerate(run.keys) if int(k) in pos]
    if not pairs:
        return {"compared": 0, "profile": cmds.profile,
                "note": "no logged command answers a replayed state"}
    mine = np.array([p[0] for p in pairs])
    theirs = np.array([p[1] for p in pairs])
    replayed = np.asarray(run.log.controls)[mine]
    wire = output_profile(cmds.profile, run.mission.airframe).wire_values(replayed)
    d_wire = np.abs(wire - cmds.wire[theirs])
    d_norm = np.abs(np.asarray(replayed, dtype=np.float32).astype(float)
                    - cmds.controls[theirs])
    bad = np.flatnonzero(d_wire.max(axis=1) > tolerance)
    t = np.asarray(run.log.t)[mine]
    first = []
    for b in bad[:5]:
        ch = int(np.argmax(d_wire[b]))
        first.append({"t_s": float(t[b]), "channel": CONTROL_NAMES[ch],
                      "logged": float(cmds.wire[theirs[b], ch]), "replayed": float(wire[b, ch])})
    return {
        "compared": len(pairs), "profile": cmds.profile, "tolerance": tolerance,
        "max_abs_diff_wire": float(d_wire.max()),
        "max_abs_diff_normalised": float(d_norm.max()),
        "rms_diff_normalised": float(np.sqrt(np.mean(d_norm ** 2))),
        "max_abs_diff_per_channel": dict(zip(CONTROL_NAMES, (float(x) for x in
                                                             d_wire.max(axis=0)), strict=True)),
        "mismatched_steps": len(bad), "match": len(bad) == 0, "first_mismatches": first,
    }


def loop_timing(data: FlightData) -> dict[str, Any]:
    """Loop timing of the logged flight: state period, arrival jitter, command latency.

    Latency is the log-record time of a command minus that of the state it answers (in the
    autopilot's log: receive -> send inside the autopilot; in the SITL's: the round trip).
    Record times that cannot be true are NaN (:mod:`autopilot.logs.tlog_records`) and left
    out; ``impossible_timestamps`` counts them.
    """
    s = data.states
    out: dict[str, Any] = {}
    if len(s) > 1:
        period = np.diff(s.t)
        out.update(state_period_ms=float(np.median(period) * 1e3),
                   state_period_std_ms=float(np.std(period) * 1e3),
                   state_rate_hz=float(1.0 / np.median(period)) if np.median(period) > 0 else 0)
    rx = s.received
    if np.isfinite(rx).sum() > 2:
        gaps = np.diff(rx[np.isfinite(rx)])
        out.update(arrival_interval_ms=float(np.mean(gaps) * 1e3),
                   arrival_jitter_ms=float(np.std(gaps) * 1e3),
                   arrival_max_gap_ms=float(gaps.max() * 1e3))
    if data.damage.impossible_timestamps:
        out["impossible_timestamps"] = data.damage.impossible_timestamps
    lat_us = latencies_us(data)
    if len(lat_us):
        out.update(command_latency_median_us=float(np.median(lat_us)),
                   command_latency_p95_us=float(np.percentile(lat_us, 95)),
                   command_latency_max_us=float(lat_us.max()),
                   command_latency_jitter_us=float(np.std(lat_us)),
                   latency_samples=len(lat_us))
    cmds = data.commands
    sent = cmds.sent[np.isfinite(cmds.sent)] if cmds is not None else np.zeros(0)
    if len(sent) > 2:
        out["command_interval_jitter_ms"] = float(np.std(np.diff(sent)) * 1e3)
    return out


def latencies_us(data: FlightData) -> np.ndarray:
    """Per-command latency [us] (empty when the log has no timed commands)."""
    s, cmds = data.states, data.commands
    if cmds is None or not np.isfinite(s.received).any():
        return np.zeros(0)
    pos = {int(k): i for i, k in enumerate(s.key)}
    lat = np.array([cmds.sent[j] - s.received[pos[int(k)]] for j, k in enumerate(cmds.key)
                    if int(k) in pos]) * 1e6
    # a command answers its state within a control period; seconds between them is a damaged
    # record time the neighbour check could not see (the log's first or last record)
    return lat[np.isfinite(lat) & (lat <= MAX_LATENCY_S * 1e6)]


def replay_result(run: ShadowRun) -> dict[str, Any]:
    """Everything ``dualduct replay`` prints, as a JSON-ready mapping."""
    steps = len(run.index)
    span = float(run.log.t[-1] - run.log.t[0]) if steps > 1 else 0.0
    return {
        "log": run.data.summary(),
        "reference": run.reference, "reference_reason": run.reason,
        "mission": run.mission.name, "mission_file": run.mission.source,
        "law": run.mission.controller.law, "notes": run.notes,
        "steps": steps, "commands": compare_commands(run),
        "tracking": tracking_metrics(run.mission, run.log),
        "timing": {"replay_wall_s": run.wall_s,
                   "replay_steps_per_s": steps / run.wall_s if run.wall_s > 0 else 0.0,
                   "replay_realtime_factor": span / run.wall_s if run.wall_s > 0 else 0.0,
                   "controller_step_median_us": float(np.median(run.log.step_time_us))
                   if steps else 0.0,
                   "logged_loop": loop_timing(run.data)},
    }
