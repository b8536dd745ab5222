"""State prediction over the measurement's age: one forward step of the control model.

A state reaches the controller ``age`` seconds after it was sampled (estimator and link
latency, measured from the stamps: :attr:`autopilot.types.VehicleState.age_s`), and the command
computed from it is then held for one control period, on average half a period more. The law
(4.18) acts on q(t) as if it were the present; with latency tau the loop loses tau w of phase at
each frequency w, which on the roll and yaw channels (gains near 8-12 1/s, servo lag 30 ms) is
the margin that is left. As in a Smith predictor (O. J. M. Smith, "Closer control of loops with
dead time", Chem. Eng. Prog. 53, 1957) and in PX4's and ArduPilot's own estimators, which
propagate the delayed sample to the present with the IMU, the controller moves the measured
state forward by tau with the acceleration its own recent command produces on the control
model (3.49):

    q''  = M^-1 (R_f N u_act - C q' - G) + D_hat
    q(t + tau)  = q + q' tau + q'' tau^2 / 2,    q'(t + tau) = q' + q'' tau

where u_act is the virtual input the actuators have reached: the commands sent, through a
first-order lag with the airframe's servo and fan time constants, and D_hat the steady
disturbance estimate (:mod:`autopilot.control.bias`; zero without it). The step is in the
thesis frame, on (q, q') of (3.19); the angles are the Euler angles of the model.
"""

from __future__ import annotations

import math

from autopilot.control.model import ControlModel
from autopilot.types import Vec6

MAX_TAU_S = 0.05  # s, longest prediction: an age beyond it is not a latency the loop can undo


def age_us(age_s: float) -> int:
    """A state's age at the 1 us resolution the flight log keeps (NAMED_VALUE_FLOAT
    ``age_us``, exact in float32 below 16 s), so a shadow replay predicts what the flight did."""
    return round(min(max(age_s, 0.0), 16.0) * 1e6)


class StatePredictor:
    """Carries the actuators' reached virtual input and moves states forward by their age.

    Parameters
    ----------
    model : ControlModel
    hold_s : float
        Added to each state's age: half the control period, the mean delay of a command held
        over one period [s].
    channels : sequence of 6 bool, optional
        Which channels (thesis order) are moved forward; the others keep the measured value.
    acceleration : bool
        Include the model's acceleration (else q(t + tau) = q + q' tau, q' unchanged).
    """

    def __init__(self, model: ControlModel, hold_s: float,
                 channels: tuple[bool, ...] = (True,) * 6, acceleration: bool = True) -> None:
        self.model = model
        self.hold_s = hold_s
        self.channels = tuple(bool(c) for c in channels)
        self.acceleration = acceleration
        af = model.airframe
        tilt = max(af.alpha.time_constant, af.beta.time_constant)
        # u = [F1x, F2x, F1z, F2z, F1y, F2y]: the horizontal parts move with the tilts, the
        # vertical parts with the fan thrust
        self._lag = (tilt, tilt, af.thrust.time_constant, af.thrust.time_constant, tilt, tilt)
        self.reset()

    def reset(self) -> None:
        self._u_act: list[float] | None = None
        self._t: float | None = None

    def record(self, t: float, u: tuple[float, ...] | Vec6) -> None:
        """The virtual input commanded at time ``t`` [s]: advance u_act toward it."""
        if self._u_act is None or self._t is None:
            self._u_act = [float(x) for x in u]
            self._t = t
            return
        dt = t - self._t
        if dt <= 0.0:
            return
        self._t = t
        ua = self._u_act
        for j in range(6):
            lag = self._lag[j]
            k = 1.0 if lag <= 0.0 else 1.0 - math.exp(-dt / lag)
            ua[j] += k * (u[j] - ua[j])

    def predict(self, q: Vec6, qdot: Vec6, age_s: float,
                d_hat: Vec6 | None = None) -> tuple[Vec6, Vec6]:
        """(q, q') moved forward by ``age_s`` plus the hold, on the control model."""
        tau = min(age_us(age_s) * 1e-6 + self.hold_s, MAX_TAU_S)
        if self._u_act is None or tau <= 0.0:
            return q, qdot
        if self.acceleration:
            acc = self.model.accelerations(q, qdot, self._u_act)
            if d_hat is not None:
                acc = [a + d for a, d in zip(acc, d_hat, strict=True)]
        else:
            acc = [0.0] * 6
        half = 0.5 * tau * tau
        on = self.channels
        return ([q[j] + qdot[j] * tau + acc[j] * half if on[j] else q[j] for j in range(6)],
                [qdot[j] + acc[j] * tau if on[j] else qdot[j] for j in range(6)])
