"""Reproduction of the thesis's simulations (sections 4.3.1 and 4.4.3), in-process.

The plant is the control model itself, integrated with RK4 (ideal actuators, no limits), the
controller runs at a fixed rate with its command held between steps. Cases: pitched hover at
30, 45 and 60 deg from rest and the thesis helix, each with ``nominal``, ``robust`` and
``adaptive``, without and with the thesis disturbance d = 5 sin t on all six channels.
Gains: 4.3.1 (nominal) L1 = L2 = 2 I; 4.4.3 (robust, adaptive) L1 = 20 I, L2 = 10 I,
delta = 10 e^(-0.1 t).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from autopilot.control.adaptive import AdaptiveOptions
from autopilot.control.laws import ControllerConfig, make_controller
from autopilot.control.model import ControlModel
from autopilot.frames import reference_to_thesis, thesis_to_state
from autopilot.mission.references import Helix, Pose, Trajectory, hold
from autopilot.types import Vec6
from autopilot.vehicle.airframe import Airframe, load_airframe

THESIS_DISTURBANCE = 5.0  # amplitude of d = 5 sin t on each channel (thesis 4.4.3)
ADAPTIVE_GAMMA = 0.2  # adaptation gain, not stated in the thesis (ASSUMED): rho_hat settles
# near the true ||d|| = 5 sqrt(6) = 12.2 instead of overshooting it tenfold on the initial step


@dataclass(frozen=True)
class Case:
    """One thesis simulation."""

    mission: str  # hover30, hover45, hover60, helix
    law: str  # nominal, robust, adaptive
    disturbed: bool
    duration: float = 30.0  # s


@dataclass
class Run:
    """Time series and metrics of one simulated case."""

    case: Case
    t: np.ndarray  # s
    pose: np.ndarray  # NED (roll, pitch, yaw [rad], north, east, down [m]), (n, 6)
    pose_ref: np.ndarray  # the reference's, same layout
    error: np.ndarray  # e, (n, 6)
    thrust: np.ndarray  # N, (n, 2)
    alpha: np.ndarray  # rad, (n, 2)
    beta: np.ndarray  # rad, (n, 2)
    rho_hat: np.ndarray  # (n,) first adaptive estimate, 0 for other laws
    q_norm: np.ndarray  # ||Q||, (n,)
    rho_channels: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))  # (n, 6) or (n, 1)
    metrics: dict = field(default_factory=dict)


def thesis_trajectory(mission: str, duration: float) -> Trajectory:
    """The thesis reference, as a NED trajectory (thesis theta = -pitch, psi = -yaw)."""
    if mission.startswith("hover"):
        theta = math.radians(float(mission[5:]))
        return Trajectory([hold(Pose((0.0, 0.0, 0.0), (0.0, -theta, 0.0)), duration)])
    if mission == "helix":
        # q_d = [pi/4, pi/3, 0, cos 0.1t, sin 0.1t, 0.1t] in the thesis frame
        return Trajectory([Helix((0.0, 0.0, 0.0), 1.0, 0.1, 0.1, (math.pi / 4, -math.pi / 3, 0.0),
                                 duration, counter_clockwise=True)])
    raise ValueError(f"unknown thesis mission {mission!r}")


def thesis_controller_config(law: str, model: ControlModel, trajectory: Trajectory,
                             disturbance: float) -> ControllerConfig:
    """Thesis gains for a law; robust gets rho from the disturbance and ||M^-1|| on the path."""
    if law == "nominal":
        return ControllerConfig(law="nominal", l1=(2.0,) * 6, l2=(2.0,) * 6, limits=False)
    l1, l2 = (20.0,) * 6, (10.0,) * 6
    if law == "robust":
        samples = np.linspace(trajectory.t0, trajectory.t_end, 50)
        minv = max(model.inv_mass_norm(reference_to_thesis(r)[0])
                   for r in map(trajectory.update, samples))
        # a margin for ||M^-1(q)|| off the reference; r = 1 keeps eps dt < 1 at 1 kHz
        rho = max(disturbance, 1e-3) * math.sqrt(6.0) * minv * 1.1
        return ControllerConfig(law="robust", l1=l1, l2=l2, robust_rho=rho, robust_bound=1.0,
                                limits=False)
    opts = AdaptiveOptions(per_channel=False, gamma=ADAPTIVE_GAMMA, delta0=10.0, delta_decay=0.1)
    return ControllerConfig(law="adaptive", l1=l1, l2=l2, adaptive=opts, limits=False)


def simulate(case: Case, airframe: Airframe | None = None, rate_hz: float = 1000.0,
             disturbance: float = THESIS_DISTURBANCE,
             config: ControllerConfig | None = None,
             profile: Callable[[float], Sequence[float]] | None = None) -> Run:
    """Fly one case on the control model; return its time series and metrics.

    Parameters
    ----------
    case : Case
    airframe : Airframe, optional
        Defaults to thesis Table 1 (``thesis_table``), as in the thesis.
    rate_hz : float
        Control and integration rate [Hz].
    disturbance : float
        Amplitude of d = A sin t when ``case.disturbed``.
    config : ControllerConfig, optional
        Override the thesis gains.
    profile : callable, optional
        d(t) of the model's generalized coordinates (body torque in thesis axes [N m],
        inertial force [N]) in place of A sin t, when ``case.disturbed``.
    """
    airframe = airframe or load_airframe("thesis_table")
    model = ControlModel(airframe)
    traj = thesis_trajectory(case.mission, case.duration)
    cfg = config or thesis_controller_config(case.law, model, traj, disturbance)
    # the thesis law as written: ideal actuators, no filter
    controller = make_controller(replace(cfg, limits=False, accel_filter_hz=(0.0,) * 6), model)
    amp = disturbance if case.disturbed else 0.0
    d_of_t = profile if profile is not None and case.disturbed else (
        lambda t: [amp * math.sin(t)] * 6)
    dt = 1.0 / rate_hz
    n = int(round(case.duration * rate_hz)) + 1
    q, qdot = [0.0] * 6, [0.0] * 6
    rec = {k: np.zeros((n, w)) for k, w in
           (("pose", 6), ("ref", 6), ("e", 6), ("T", 2), ("a", 2), ("b", 2), ("rho", 6), ("Q", 1))}

    def deriv(t: float, x: Vec6, v: Vec6, u: Vec6) -> Vec6:
        return model.accelerations(x, v, u, list(d_of_t(t)))

    for k in range(n):
        t = k * dt
        ref = traj.update(t)
        state = thesis_to_state(t, q, qdot)
        out = controller.update(t, state, ref)
        rec["pose"][k] = (*state.attitude, *state.position)
        rec["ref"][k] = (*ref.attitude, *ref.position)
        rec["e"][k] = out.error
        rec["T"][k], rec["a"][k], rec["b"][k] = (out.command.thrust, out.command.alpha,
                                                 out.command.beta)
        rec["rho"][k, :len(out.rho_hat)] = out.rho_hat
        rec["Q"][k] = out.q_norm
        u = list(out.u)
        # RK4 of (q, q') with u held over the step
        a1 = deriv(t, q, qdot, u)
        q2 = [q[i] + 0.5 * dt * qdot[i] for i in range(6)]
        v2 = [qdot[i] + 0.5 * dt * a1[i] for i in range(6)]
        a2 = deriv(t + 0.5 * dt, q2, v2, u)
        q3 = [q[i] + 0.5 * dt * v2[i] for i in range(6)]
        v3 = [qdot[i] + 0.5 * dt * a2[i] for i in range(6)]
        a3 = deriv(t + 0.5 * dt, q3, v3, u)
        q4 = [q[i] + dt * v3[i] for i in range(6)]
        v4 = [qdot[i] + dt * a3[i] for i in range(6)]
        a4 = deriv(t + dt, q4, v4, u)
        q = [q[i] + dt / 6.0 * (qdot[i] + 2 * v2[i] + 2 * v3[i] + v4[i]) for i in range(6)]
        qdot = [qdot[i] + dt / 6.0 * (a1[i] + 2 * a2[i] + 2 * a3[i] + a4[i]) for i in range(6)]
        if not all(math.isfinite(x) for x in q + qdot):
            n = k + 1
            break
    times = np.arange(n) * dt
    width = 6 if cfg.law == "adaptive" and cfg.adaptive.per_channel else 1
    run = Run(case, times, rec["pose"][:n], rec["ref"][:n], rec["e"][:n], rec["T"][:n],
              rec["a"][:n], rec["b"][:n], rec["rho"][:n, 0], rec["Q"][:n, 0],
              rec["rho"][:n, :width])
    run.metrics = metrics(run)
    return run


def metrics(run: Run) -> dict:
    """Max |e| in the first 5 s, in seconds 5-10 and in the last 5 s, RMS error, peaks."""
    t, err = run.t, np.abs(run.error)
    worst = err.max(axis=1)
    end = run.case.duration
    diverged = len(t) and t[-1] < end - 1e-9

    def window(a: float, b: float) -> float:
        sel = (t >= a) & (t <= b)
        return float(worst[sel].max()) if sel.any() else math.inf

    return {
        "mission": run.case.mission,
        "law": run.case.law,
        "disturbed": run.case.disturbed,
        "max_err_first_5s": window(0.0, 5.0),
        "max_err_5_10s": window(5.0, 10.0),
        "max_err_last_5s": math.inf if diverged else window(end - 5.0, end),
        "rms_err": float(np.sqrt(np.mean(err ** 2))),
        "max_pos_err_last_5s": math.inf if diverged else
        float(err[t >= end - 5.0, 3:].max()),
        "final_rho_hat": float(run.rho_hat[-1]),
        "peak_thrust_n": float(run.thrust.max()),
        "diverged": bool(diverged),
    }


MISSIONS = ("hover30", "hover45", "hover60", "helix")
LAWS = ("nominal", "robust", "adaptive")


def all_cases(duration: float = 30.0) -> list[Case]:
    """Every thesis case: 4 missions x 3 laws x (undisturbed, disturbed)."""
    return [Case(m, law, dist, duration) for m in MISSIONS for dist in (False, True)
            for law in LAWS]


def write_plots(run: Run, out_dir: Path) -> list[Path]:
    """Thesis-style PNGs of one run: attitude and position vs reference, tilts and thrusts."""
    from autopilot.analysis.plots import (
        ANGLE_NAMES,
        AXIS_NAMES,
        actuator_figure,
        save,
        tracking_figure,
    )

    c = run.case
    stem = f"{c.mission}_{c.law}_{'disturbed' if c.disturbed else 'clean'}"
    title = f"{c.mission}, {c.law}, {'d = 5 sin t' if c.disturbed else 'no disturbance'}"
    return [
        save(tracking_figure(run.t, np.degrees(run.pose[:, :3]), np.degrees(run.pose_ref[:, :3]),
                             ANGLE_NAMES, "deg", title), out_dir / f"{stem}_attitude.png"),
        save(tracking_figure(run.t, run.pose[:, 3:], run.pose_ref[:, 3:], AXIS_NAMES, "m",
                             title), out_dir / f"{stem}_position.png"),
        save(actuator_figure(run.t, run.thrust, run.alpha, run.beta, title),
             out_dir / f"{stem}_actuators.png"),
    ]
