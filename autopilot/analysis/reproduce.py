"""Reproduction of the thesis's simulations (sections 4.3.1 and 4.4.3), in-process.

The plant is the control model itself, integrated with RK4 (ideal actuators, no limits), the
controller runs at a fixed rate with its command held between steps. Cases: pitched hover at
30, 45 and 60 deg from rest and the thesis helix, each with ``nominal``, ``robust`` and
``adaptive``, without and with the thesis disturbance d = 5 sin t on all six channels.
Gains: 4.3.1 (nominal) L1 = L2 = 2 I; 4.4.3 (robust, adaptive) L1 = 20 I, L2 = 10 I,
delta = 10 e^(-0.1 t).

A run ends as "diverged at t = ... s (reason)" when a state, in any RK4 substep, is not finite
or reaches the Euler singularity cos(theta) < 1e-3 of J(phi, theta) (3.18).

The nominal law diverges with d in every mission, as the model says it must. The law cancels
the dynamics exactly, so e'' + (L1 + L2) e' + L1 L2 e = M^-1(q) d (4.14), (4.18), a gain of
1 / |(j + 2)^2| = 1/5 at the 1 rad/s of d with L1 = L2 = 2. On the angles M^-1 d is about
5 N m / I_p = 17-25 rad/s^2 (Table 1 inertias 0.2-0.3 kg m^2): at theta = 45 deg the forced
error is 8.9, 3.4 and 5.7 rad in phi, theta and psi, and theta is 0.79 rad from pi/2. The
hover45 run reaches the singularity at 7.1 s, at any step from 0.5 to 2 ms. The same law
stays bounded with d of 1.5 N m or less, with d on the forces only, or with L1 = L2 = 10.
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
SINGULAR_COS = 1e-3  # cos(theta) below which J(phi, theta) (3.18) counts as singular: the run
# has diverged (theta within 1e-3 rad of +-pi/2, where the thesis coordinates break down)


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
    diverged_at: float | None = None  # s, when the state left the model's domain
    divergence: str = ""  # why
    metrics: dict = field(default_factory=dict)


class Divergence(Exception):
    """The simulated state left the model's domain at ``t`` [s], for ``reason``."""

    def __init__(self, t: float, reason: str) -> None:
        super().__init__(f"diverged at t = {t:.3f} s ({reason})")
        self.t = t
        self.reason = reason


def check_state(t: float, q: Sequence[float], qdot: Sequence[float]) -> None:
    """Raise :class:`Divergence` unless (q, q') is finite and off the Euler singularity.

    det J(phi, theta) = cos(theta) (3.18): M(q) (3.24) is singular there and the forward
    dynamics divide by it, so the run ends once cos(theta) < ``SINGULAR_COS``. A state past
    the singularity (cos(theta) < 0) is caught too, however far a step jumped.
    """
    if not all(math.isfinite(x) for x in (*q, *qdot)):
        raise Divergence(t, "non-finite state")
    c = math.cos(q[1])
    if c < SINGULAR_COS:
        raise Divergence(t, f"Euler singularity, cos(theta) = {c:.2g} < {SINGULAR_COS:g}")


def rk4_step(deriv: Callable[[float, Vec6, Vec6, Vec6], Vec6], t: float, q: Vec6, qdot: Vec6,
             u: Vec6, dt: float) -> tuple[Vec6, Vec6]:
    """One RK4 step of (q, q') with u held; every substep state is checked before the model
    sees it, and the result too (:func:`check_state`)."""
    h = 0.5 * dt
    a1 = deriv(t, q, qdot, u)
    q2 = [q[i] + h * qdot[i] for i in range(6)]
    v2 = [qdot[i] + h * a1[i] for i in range(6)]
    check_state(t + h, q2, v2)
    a2 = deriv(t + h, q2, v2, u)
    q3 = [q[i] + h * v2[i] for i in range(6)]
    v3 = [qdot[i] + h * a2[i] for i in range(6)]
    check_state(t + h, q3, v3)
    a3 = deriv(t + h, q3, v3, u)
    q4 = [q[i] + dt * v3[i] for i in range(6)]
    v4 = [qdot[i] + dt * a3[i] for i in range(6)]
    check_state(t + dt, q4, v4)
    a4 = deriv(t + dt, q4, v4, u)
    q_new = [q[i] + dt / 6.0 * (qdot[i] + 2 * v2[i] + 2 * v3[i] + v4[i]) for i in range(6)]
    v_new = [qdot[i] + dt / 6.0 * (a1[i] + 2 * a2[i] + 2 * a3[i] + a4[i]) for i in range(6)]
    check_state(t + dt, q_new, v_new)
    return q_new, v_new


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
             profile: Callable[[float], Sequence[float]] | None = None,
             q0: Sequence[float] | None = None) -> Run:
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
    q0 : sequence of 6 float, optional
        Initial q (thesis order, at rest); default the origin, level.

    A state that leaves the model's domain ends the run early (:class:`Divergence`): the run
    keeps the samples before it, ``diverged_at`` and ``divergence`` say when and why.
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
    q, qdot = [float(x) for x in q0] if q0 is not None else [0.0] * 6, [0.0] * 6
    rec = {k: np.zeros((n, w)) for k, w in
           (("pose", 6), ("ref", 6), ("e", 6), ("T", 2), ("a", 2), ("b", 2), ("rho", 6), ("Q", 1))}

    def deriv(t: float, x: Vec6, v: Vec6, u: Vec6) -> Vec6:
        return model.accelerations(x, v, u, list(d_of_t(t)))

    done = 0  # samples recorded
    divergence: Divergence | None = None
    try:
        check_state(0.0, q, qdot)
        for k in range(n):
            t = k * dt
            ref = traj.update(t)
            state = thesis_to_state(t, q, qdot)
            out = controller.update(t, state, ref)
            u = list(out.u)
            if not all(math.isfinite(x) for x in u):
                raise Divergence(t, "non-finite virtual input u (4.23)")
            rec["pose"][k] = (*state.attitude, *state.position)
            rec["ref"][k] = (*ref.attitude, *ref.position)
            rec["e"][k] = out.error
            rec["T"][k], rec["a"][k], rec["b"][k] = (out.command.thrust, out.command.alpha,
                                                     out.command.beta)
            rec["rho"][k, :len(out.rho_hat)] = out.rho_hat
            rec["Q"][k] = out.q_norm
            done = k + 1
            if done == n:
                break
            q, qdot = rk4_step(deriv, t, q, qdot, u, dt)
    except Divergence as exc:
        divergence = exc
    n = done
    times = np.arange(n) * dt
    width = 6 if cfg.law == "adaptive" and cfg.adaptive.per_channel else 1
    run = Run(case, times, rec["pose"][:n], rec["ref"][:n], rec["e"][:n], rec["T"][:n],
              rec["a"][:n], rec["b"][:n], rec["rho"][:n, 0], rec["Q"][:n, 0],
              rec["rho"][:n, :width],
              divergence.t if divergence else None, divergence.reason if divergence else "")
    run.metrics = metrics(run)
    return run


def metrics(run: Run) -> dict:
    """Max |e| in the first 5 s, in seconds 5-10 and in the last 5 s, RMS error, peaks.

    A diverged run's error is unbounded: every window it did not fly to the end, its RMS error
    and its peak thrust are inf (null in JSON); ``diverged_at_s`` and ``divergence`` name it.
    """
    t, err = run.t, np.abs(run.error)
    end = run.case.duration
    stop = run.diverged_at
    diverged = stop is not None

    def window(a: float, b: float, cols: slice = slice(None)) -> float:
        sel = (t >= a) & (t <= b)
        if (stop is not None and stop < b) or not sel.any():
            return math.inf
        return float(err[sel, cols].max())

    return {
        "mission": run.case.mission,
        "law": run.case.law,
        "disturbed": run.case.disturbed,
        "max_err_first_5s": window(0.0, 5.0),
        "max_err_5_10s": window(5.0, 10.0),
        "max_err_last_5s": window(end - 5.0, end),
        "rms_err": math.inf if diverged else float(np.sqrt(np.mean(err ** 2))),
        "max_pos_err_last_5s": window(end - 5.0, end, slice(3, None)),
        "final_rho_hat": float(run.rho_hat[-1]) if len(t) else 0.0,
        "peak_thrust_n": math.inf if diverged else float(run.thrust.max()),
        "diverged": diverged,
        "diverged_at_s": stop,
        "divergence": run.divergence,
    }


def divergence_text(run_metrics: dict) -> str:
    """'diverged at t = ... s (reason)' of a diverged run's metrics, '' otherwise."""
    if not run_metrics["diverged"]:
        return ""
    return f"diverged at t = {run_metrics['diverged_at_s']:.3f} s ({run_metrics['divergence']})"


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
    if run.diverged_at is not None:
        title += f"\n{divergence_text(run.metrics)}"
    return [
        save(tracking_figure(run.t, np.degrees(run.pose[:, :3]), np.degrees(run.pose_ref[:, :3]),
                             ANGLE_NAMES, "deg", title), out_dir / f"{stem}_attitude.png"),
        save(tracking_figure(run.t, run.pose[:, 3:], run.pose_ref[:, 3:], AXIS_NAMES, "m",
                             title), out_dir / f"{stem}_position.png"),
        save(actuator_figure(run.t, run.thrust, run.alpha, run.beta, title),
             out_dir / f"{stem}_actuators.png"),
    ]
