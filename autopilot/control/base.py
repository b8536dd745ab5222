"""The controller interface and the thesis tracking structure shared by three laws.

Every controller is ``update(t, state, reference) -> ControlOutput`` (NED/FRD in and out).

Thesis structure (4.14), (4.18), (4.23), (4.44): e = q - q_d, Q = e' + L1 e,
nu = q_d'' - L1 e' - L2 Q + u2, u = N^-1 R_f^-1 (M nu + C q' + G), so that
Q' = -L2 Q + u2 + M^-1 d. The laws differ only in the disturbance-rejection term u2.
"""

from __future__ import annotations

from typing import Protocol

from autopilot.control.allocation import SlewLimit, allocate
from autopilot.control.bias import BiasEstimate, BiasOptions
from autopilot.control.filters import LowPass
from autopilot.control.model import ControlModel
from autopilot.control.prediction import StatePredictor
from autopilot.frames import reference_to_thesis, state_to_thesis, wrap_angle
from autopilot.types import ControlOutput, Reference, Vec6, VehicleState


class Controller(Protocol):
    """One control step: measured state and reference in, actuator command out."""

    name: str

    def update(self, t: float, state: VehicleState, reference: Reference) -> ControlOutput:
        """Compute the actuator command at time ``t`` [s]."""
        ...

    def reset(self) -> None:
        """Forget internal state (integrators, adaptive estimates)."""
        ...


class RejectionTerm(Protocol):
    """The law-specific term u2 of nu, with any state it adapts."""

    def u2(self, t: float, q_err: Vec6, q: Vec6, segment: int) -> Vec6:
        """u2 for the current composite error Q (thesis order)."""
        ...

    def adapt(self, t: float, q_err: Vec6, q: Vec6, saturated: bool,
              on_ground: bool = False) -> None:
        """Advance any adaptive state after the step's allocation is known; ``on_ground``:
        the reference stands the vehicle on the ground, where no disturbance is learnt."""
        ...

    def estimate(self) -> tuple[float, ...]:
        """Current adaptive estimate(s), empty when the term does not adapt."""
        ...

    def reset(self) -> None:
        ...


def tracking_errors(q: Vec6, qdot: Vec6, qd: Vec6, qd_dot: Vec6,
                    l1: Vec6) -> tuple[Vec6, Vec6, Vec6]:
    """e (angles wrapped to (-pi, pi]), e' and Q = e' + L1 e (4.14)."""
    e = [wrap_angle(q[0] - qd[0]), wrap_angle(q[1] - qd[1]), wrap_angle(q[2] - qd[2]),
         q[3] - qd[3], q[4] - qd[4], q[5] - qd[5]]
    edot = [a - b for a, b in zip(qdot, qd_dot, strict=True)]
    big_q = [ed + k * ee for ed, k, ee in zip(edot, l1, e, strict=True)]
    return e, edot, big_q


class TrackingController:
    """The thesis computed-torque tracking law with a pluggable rejection term u2.

    Parameters
    ----------
    name : str
        Law name reported in logs (``nominal``, ``robust``, ``adaptive``).
    model : ControlModel
        The control model of the airframe flown.
    l1, l2 : sequence of 6 float
        Diagonal gains L1 [1/s] and L2 [1/s], thesis order (roll, pitch, yaw, x, y, z).
    term : RejectionTerm
        Computes u2 (4.18: zero; 4.31: robust; 4.51: adaptive).
    limits : bool
        Allocate within the airframe's actuator limits (False: ideal actuators).
    accel_filter_hz : sequence of 6 float, optional
        Low-pass cutoffs [Hz] on nu per channel (:mod:`autopilot.control.filters`); 0 or
        omitted: the thesis law as written.
    rate_limits : bool
        Rate-aware allocation: no set-point moves faster than its actuator's slew rate.
    bias : BiasOptions, optional
        The steady-disturbance estimate D_hat (:mod:`autopilot.control.bias`); u2 gets -D_hat.
    predictor : StatePredictor, optional
        Moves each state forward by its age before the law sees it
        (:mod:`autopilot.control.prediction`).
    """

    def __init__(self, name: str, model: ControlModel, l1: Vec6, l2: Vec6,
                 term: RejectionTerm, limits: bool = True,
                 accel_filter_hz: Vec6 | None = None, rate_limits: bool = False,
                 bias: BiasOptions | None = None,
                 predictor: StatePredictor | None = None) -> None:
        self.name = name
        self.model = model
        self.l1 = [float(x) for x in l1]
        self.l2 = [float(x) for x in l2]
        self.term = term
        self.limits = limits
        self.accel_filter = LowPass(accel_filter_hz or [0.0] * 6)
        self.slew = SlewLimit(model.airframe, limits and rate_limits)
        self.bias = BiasEstimate(bias) if bias is not None and bias.active else None
        self.predictor = predictor

    def reset(self) -> None:
        self.term.reset()
        self.accel_filter.reset()
        self.slew.reset()
        if self.bias is not None:
            self.bias.reset()
        if self.predictor is not None:
            self.predictor.reset()

    def update(self, t: float, state: VehicleState, reference: Reference) -> ControlOutput:
        q, qdot = state_to_thesis(state)
        bias = self.bias
        if self.predictor is not None:
            q, qdot = self.predictor.predict(q, qdot, state.age_s,
                                             bias.d_hat if bias is not None else None)
        qd, qd_dot, qd_ddot = reference_to_thesis(reference)
        e, edot, big_q = tracking_errors(q, qdot, qd, qd_dot, self.l1)
        u2 = self.term.u2(t, big_q, q, reference.segment)
        if bias is not None:
            u2 = [a - b for a, b in zip(u2, bias.d_hat, strict=True)]
        l1, l2 = self.l1, self.l2
        nu = [qd_ddot[i] - l1[i] * edot[i] - l2[i] * big_q[i] + u2[i] for i in range(6)]
        nu = self.accel_filter.update(t, nu)
        u = self.model.virtual_input(q, qdot, nu)
        alloc = allocate(u, self.model, (q[0], q[1], q[2]), self.limits, self.slew.box(t))
        self.slew.record(t, alloc.command, alloc.u)
        self.term.adapt(t, big_q, q, alloc.saturated, reference.near_ground)
        if bias is not None:
            bias.adapt(t, big_q, alloc.torque_scale, alloc.force_scale, reference.near_ground)
        if self.predictor is not None:
            self.predictor.record(t, alloc.u)
        q_norm = sum(x * x for x in big_q) ** 0.5
        return ControlOutput(alloc.command, alloc.u, tuple(e), q_norm, self.term.estimate(),
                             alloc.saturated, (alloc.torque_scale, alloc.force_scale),
                             bias=tuple(bias.d_hat) if bias is not None else ())
