"""A minimal control law to copy: the interface every law implements, with its units.

A law is any object with a ``name``, ``update(t, state, reference) -> ControlOutput`` and
``reset()`` (:class:`autopilot.control.base.Controller`, a Protocol: no base class needed).
The flight calls ``update`` once per control period (the mission's ``controller.rate_hz``)
with a fresh measured state, and sends what it returns to the flight controller.

``update`` receives, all in the MAVLink frames (:mod:`autopilot.types`):

* ``t`` [s]: mission time, 0 at the first armed state;
* ``state`` (:class:`~autopilot.types.VehicleState`): ``position`` [m] and ``velocity`` [m/s]
  in local NED (x north, y east, z down), ``attitude`` [rad] ZYX Euler (roll, pitch positive
  nose-up, yaw positive clockwise from above), ``rates`` [rad/s] body FRD (p, q, r), ``t`` [s]
  the sample's time on the flight controller's clock, ``age_s`` [s] how old it is;
* ``reference`` (:class:`~autopilot.types.Reference`): the wanted ``position`` [m],
  ``velocity`` [m/s], ``acceleration`` [m/s^2] (NED), ``attitude`` [rad], ``attitude_rate``
  [rad/s] and ``attitude_acc`` [rad/s^2] (Euler-angle derivatives, not body rates), the
  mission ``segment`` index and ``near_ground`` (standing on the ground: adapt nothing).

It returns a :class:`~autopilot.types.ControlOutput`: ``command`` the set-points of both ducts
(1 right, 2 left): ``thrust`` [N], ``alpha`` [rad] longitudinal tilt (positive tilts thrust
forward), ``beta`` [rad] lateral tilt (positive to the left); ``u`` [N] the virtual input
realised; ``error`` e = q - q_d in the thesis order (rad, rad, rad, m, m, m), which the
loss-of-control abort watches; ``q_norm`` a scalar tracking error for the logs; ``rho_hat``
adaptive estimates (empty here); ``saturated`` whether allocation degraded the wanted wrench.
The flight normalises ``command`` with the airframe's ranges; a command outside them or NaN is
replaced by the level-hover trim (:func:`autopilot.flight.step.control_step`).

The control model works in the thesis frame (x north, y west, z up; q = [phi, theta, psi,
X, Y, Z]); :mod:`autopilot.frames` is the one place that converts. This template is the
computed-torque PD of the thesis (4.18) with u2 = 0, step by step, with the low-pass on nu
that keeps measurement noise out of the tilt servos (without it the shipped missions fail
their tilt-rate acceptance). Fly it in process with
``fly_in_process(mission, plant, controller=TemplateLaw(ControlModel(mission.airframe)))``
(``examples/custom_law.py``).
"""

from __future__ import annotations

from collections.abc import Sequence

from autopilot.control.allocation import allocate
from autopilot.control.base import tracking_errors
from autopilot.control.filters import LowPass
from autopilot.control.model import ControlModel
from autopilot.frames import reference_to_thesis, state_to_thesis
from autopilot.types import ControlOutput, Reference, VehicleState


class TemplateLaw:
    """Computed-torque PD tracking: nu = q_d'' - L1 e' - L2 (e' + L1 e).

    Parameters
    ----------
    model : ControlModel
        The airframe's control model (mass, inertia, duct geometry, actuator ranges).
    l1, l2 : sequence of 6 float
        Diagonal gains [1/s], thesis order (roll, pitch, yaw, X, Y, Z); a mission's
        ``controller.L1`` / ``L2`` are these.
    accel_filter_hz : sequence of 6 float
        Low-pass cutoffs on nu per channel [Hz], 0 = unfiltered; a mission's
        ``controller.accel_filter_hz``.
    limits : bool
        Allocate within the actuator ranges (False: ideal actuators).
    """

    name = "template"  # reported in logs and summaries

    def __init__(self, model: ControlModel, l1: Sequence[float] = (4.0,) * 6,
                 l2: Sequence[float] = (4.0,) * 6,
                 accel_filter_hz: Sequence[float] = (20.0, 10.0, 20.0, 4.0, 4.0, 4.0),
                 limits: bool = True) -> None:
        self.model = model
        self.l1 = [float(k) for k in l1]  # 1/s
        self.l2 = [float(k) for k in l2]  # 1/s
        self.nu_filter = LowPass(accel_filter_hz)  # the law's only state
        self.limits = limits

    def reset(self) -> None:
        """Forget internal state (the filter's): the next step starts afresh."""
        self.nu_filter.reset()

    def update(self, t: float, state: VehicleState, reference: Reference) -> ControlOutput:
        """The actuator command answering ``state`` at mission time ``t`` [s]."""
        # q [rad, m], q' [rad/s (Euler-angle rates), m/s] and the reference's q_d, q_d', q_d''
        q, qdot = state_to_thesis(state)
        qd, qd_dot, qd_ddot = reference_to_thesis(reference)
        # e [rad, m] (angles wrapped), e' [rad/s, m/s], Q = e' + L1 e
        e, edot, big_q = tracking_errors(q, qdot, qd, qd_dot, self.l1)
        # the wanted generalised acceleration nu [rad/s^2, m/s^2]
        nu = [qd_ddot[i] - self.l1[i] * edot[i] - self.l2[i] * big_q[i] for i in range(6)]
        nu = self.nu_filter.update(t, nu)
        # the virtual input u [N] = N^-1 R_f^-1 (M nu + C q' + G) that produces it
        u = self.model.virtual_input(q, qdot, nu)
        # thrusts [N] and tilts [rad] within the ranges, torque kept before force when not all fit
        alloc = allocate(u, self.model, (q[0], q[1], q[2]), self.limits)
        return ControlOutput(
            command=alloc.command, u=alloc.u, error=tuple(e),
            q_norm=sum(x * x for x in big_q) ** 0.5, rho_hat=(), saturated=alloc.saturated,
            wrench_scale=(alloc.torque_scale, alloc.force_scale))
