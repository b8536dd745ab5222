"""Steady-disturbance rejection inside the thesis structure: a projected estimate of the
constant part of M^-1 d per channel.

Why. With u2 from (4.31) or (4.51) the error dynamics Q' = -L2 Q + u2 + M^-1 d (4.23) only bound
Q by the boundary layer: a constant part of the lumped disturbance, e.g. the torque
m g (h sin(theta) - s cos(theta)) of a centre of mass off the pivots, or the weight of a mass
the model does not know, leaves a steady error that nothing integrates away.

The estimate. Split the lumped disturbance per channel as (M^-1 d)_j = D_j + w_j(t), D_j constant
(or slowly varying), and let u2 = u2_rob - D_hat with u2_rob the robust or adaptive term of the
law. With D~ = D_hat - D the error dynamics become

    Q_j' = -L2_j Q_j + u2_rob_j - D~_j + w_j                                    (4.23)

and with V = sum_j (Q_j^2 / 2 + D~_j^2 / (2 Gamma_j)) and the gradient law

    D_hat_j' = Gamma_j Q_j          (projected into |D_hat_j| <= D_max_j)

the cross terms -Q_j D~_j + D~_j D_hat_j' / Gamma_j cancel, so

    V' = sum_j ( -L2_j Q_j^2 + Q_j (u2_rob_j + w_j) )

which is the thesis's expression for the remaining time-varying part w: (4.26)-(4.35) for the
robust term and (4.45)-(4.56) for the adaptive one go through unchanged, with rho_j now bounding
|w_j| instead of |D_j + w_j|. Projection keeps this true: when the update would leave the box it
is stopped, which only adds a term D~_j D_hat_j' / Gamma_j <= 0 to V' (Ioannou and Sun, Robust
Adaptive Control, 1996, section 8.5.5; Krstic, Kanellakopoulos and Kokotovic, Nonlinear and
Adaptive Control Design, 1995, appendix E), as long as |D_j| <= D_max_j. For a constant D with
w = 0 the closed loop of channel j is linear, Q_j'' + L2_j Q_j' + Gamma_j Q_j = 0 (away from the
boundary layer), so Q_j -> 0, D_hat_j -> D_j and, through e' = -L1 e + Q (4.14), e_j -> 0: zero
steady attitude and position error. Gamma_j = L2_j^2 / 4 is critically damped; the settling
time is about 8 / L2_j. This is the disturbance-observer view of integral action
(W.-H. Chen et al., "Disturbance-observer-based control and related methods", IEEE Trans. Ind.
Electron. 63(2), 2016): D_hat = Gamma integral of Q = Gamma (e + L1 integral of e) + const.

Anti-windup and the ground. The update stops while the allocation saturates (the error then
says nothing about the disturbance the vehicle could reject), and while the reference stands
the vehicle on the ground (take-off and touchdown) the estimate decays to zero with a time
constant ``ground_decay_s``: ground contact is no disturbance to learn, and an estimate learnt
against the ground would keep the vehicle pressed down or tipped over once it lifts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.types import Vec6

_MAX_DT = 0.1  # s, longest step integrated at once (a stalled loop must not jump the estimate)


@dataclass(frozen=True)
class BiasOptions:
    """Gains and bounds of the steady-disturbance estimate (thesis order: roll, pitch, yaw,
    north, west, up of the thesis frame; the mission YAML gives the same channel order)."""

    gain: tuple[float, ...] = (0.0,) * 6  # Gamma_j [1/s^2]: D_hat_j' = Gamma_j Q_j; 0: off
    bound: tuple[float, ...] = (math.inf,) * 6  # D_max_j [rad/s^2 or m/s^2], projection box
    ground_decay_s: float = 0.5  # s, time constant of the decay to 0 on the ground

    @property
    def active(self) -> bool:
        return any(g > 0.0 for g in self.gain)


class BiasEstimate:
    """D_hat per channel: its share of u2 is -D_hat.

    Parameters
    ----------
    options : BiasOptions
    """

    def __init__(self, options: BiasOptions) -> None:
        self.options = options
        self.d_hat = [0.0] * 6
        self._t_prev: float | None = None

    def reset(self) -> None:
        self.d_hat = [0.0] * 6
        self._t_prev = None

    def u2(self) -> Vec6:
        """The estimate's share of u2: -D_hat (cancels the constant part of M^-1 d)."""
        return [-x for x in self.d_hat]

    def adapt(self, t: float, q_err: Vec6, torque_kept: float, force_kept: float,
              on_ground: bool) -> None:
        """Advance D_hat by one step of the gradient law (frozen, or decaying on the ground).

        Parameters
        ----------
        t : float
            Time of the step [s].
        q_err : Vec6
            Q = e' + L1 e of this step, thesis order.
        torque_kept, force_kept : float
            Fractions of the wanted torque and force deviation the allocation kept
            (:class:`autopilot.control.allocation.Allocation`): below 1 the attitude channels,
            or the translation channels, saturate and their estimates hold.
        on_ground : bool
            The reference stands the vehicle on the ground.
        """
        o = self.options
        dt = 0.0 if self._t_prev is None else min(max(t - self._t_prev, 0.0), _MAX_DT)
        self._t_prev = t
        if dt == 0.0:
            return
        d = self.d_hat
        if on_ground:
            k = math.exp(-dt / o.ground_decay_s) if o.ground_decay_s > 0.0 else 0.0
            for j in range(6):
                d[j] *= k
            return
        frozen = (torque_kept < 1.0,) * 3 + (torque_kept < 1.0 or force_kept < 1.0,) * 3
        for j in range(6):
            g = o.gain[j]
            if g > 0.0 and not frozen[j]:
                b = o.bound[j]
                d[j] = min(max(d[j] + g * q_err[j] * dt, -b), b)
