"""The adaptive robust law (4.44), (4.49), (4.51), in the thesis's scalar form and per channel.

Scalar (thesis): rho_hat' = gamma ||Q|| ||M^-1|| (4.49),
u2 = -rho_hat^2 ||M^-1||^2 Q / (rho_hat ||Q|| ||M^-1|| + delta(t)) (4.51),
delta(t) = delta0 e^(-lambda t), an L1 function (4.52).

Per channel: with a bound per channel |(M^-1 d)_j| <= rho_j the Lyapunov argument of
(4.45)-(4.56) holds channel by channel: rho_j' = gamma |Q_j|, u2_j = -rho_j^2 Q_j /
(rho_j |Q_j| + delta). It does not push all six axes with the norm set by the smallest inertia,
so it stays within the actuators where the scalar law saturates them.

Practical additions, each switchable: a floor on delta (a boundary layer against chattering
once delta has decayed), projection of rho_hat into [0, rho_max], adaptation frozen while the
allocation saturates (anti-windup), a dead zone on |Q_j|, and delta restarted at each new
mission segment (the thesis's remedy for chattering when the disturbance changes). Adaptation
always holds while the reference stands the vehicle on the ground: ground contact is no
disturbance to learn.

Leakage (``leakage``), so the estimate can fall again once a disturbance is gone ((4.49) only
grows, and noise alone pumps it to its bound):

* ``sigma``, the sigma-modification of Ioannou and Kokotovic (1983):
  rho_j' = gamma (|Q_j| - sigma (rho_j - rho0)); rho_j settles where the mean |Q_j| equals
  sigma (rho_j - rho0) and decays at the rate gamma sigma without error;
* ``e``, the e-modification of Narendra and Annaswamy (1987):
  rho_j' = gamma |Q_j| (1 - nu (rho_j - rho0)); the leakage scales with the error, so the
  estimate stays where it is at zero error and is held below rho0 + 1/nu.

``leakage_gain`` is sigma [unit of Q] or nu [1/unit of rho], one per channel (the scalar form
uses the first, on ||Q|| ||M^-1||).

Where the sigma-modified estimate settles, and so the factor between it and the disturbance's
bound, follows from the closed loop. With the nominal part Q_j' = -L2_j Q_j + (M^-1 d)_j + u2_j
and the gain-capped boundary layer (``max_gain`` G_j above delta(t)), u2_j = -rho_j Q_j /
(|Q_j| + rho_j / G_j). A constant (M^-1 d)_j = D_j then settles where L2_j Q_j - u2_j = D_j and
|Q_j| = sigma_j rho_j, that is rho_j = f_j D_j (:func:`sigma_settling_factor`):

    f_j = 1 / (sigma_j (L2_j + G_j / (1 + sigma_j G_j)))

independent of D_j, so the estimate is proportional to the bound it estimates. A slow
sinusoid of amplitude D_j gives about 2/pi of that (the mean of |sin|). The price is tracking:
the steady error is |Q_j| = sigma_j f_j D_j against D_j / (L2_j + G_j) of the cap-pinned law,
about (1 + sigma_j G_j) times larger. ``leakage_factor`` in a mission sets sigma_j per channel
from a wanted f (:func:`sigma_for_factor`). Noise adds its own mean |Q_f| / sigma_j.

Two further practical additions against sensor noise, both off by default (thesis behaviour):

* ``q_filter`` (rad/s per channel): u2 and the adaptation see Q_f, Q through a first-order
  low-pass Q_f' = w_f (Q - Q_f), instead of Q. Inside the boundary layer (4.51) is a linear gain
  k = rho^2 / delta on Q; with measured position and rate noise that gain goes straight into
  the actuators (a noisy position channel jitters the duct tilts, whose reaction moments
  (3.43) land on the weak pitch axis). Through the filter the term keeps its full gain at the
  disturbance frequencies (well below w_f it is (4.51) itself) while above w_f it rolls off like
  an integrator k w_f / s, so a small delta no longer amplifies noise. The adaptation (4.49)
  integrates |Q_f| instead of |Q|, so noise alone no longer pumps rho_hat up.
* ``max_gain`` (1/s per channel): a boundary layer that scales with the estimate,
  delta_j = max(delta(t), rho_j^2 / max_gain_j), so the small-signal gain of u2_j never exceeds
  max_gain_j, whatever rho_j has grown to. The Lyapunov argument of (4.45)-(4.56) then holds
  with this larger (bounded) delta_j in place of delta(t), as it does for the delta floor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.control.model import ControlModel
from autopilot.types import Vec6

_MAX_DT = 0.1  # s, longest step integrated at once (a stalled loop must not jump rho_hat)
LEAKAGE = ("none", "sigma", "e")


@dataclass(frozen=True)
class AdaptiveOptions:
    """Gains and practical additions of the adaptive law (thesis 4.4.3 values as defaults)."""

    per_channel: bool = True  # per-channel form; False: the thesis's scalar (4.49), (4.51)
    gamma: float = 1.0  # adaptation gain [1/(unit of Q) per s]; the thesis does not give it
    delta0: float = 10.0  # delta(0) of (4.51), thesis 4.4.3
    delta_decay: float = 0.1  # lambda of delta(t) = delta0 e^(-lambda t) [1/s], thesis 4.4.3
    delta_floor: float = 0.0  # lower bound on delta (0: thesis, asymptotic but chatters)
    rho0: float = 0.0  # initial rho_hat
    rho_max: tuple[float, ...] = (math.inf,) * 6  # projection bound (scalar law uses [0])
    dead_zone: float = 0.0  # no adaptation while |Q_j| (or ||Q||) is below this
    freeze_on_saturation: bool = False  # anti-windup: no adaptation while saturated
    reset_delta_on_segment: bool = False  # restart delta(t) at each new mission segment
    q_filter: tuple[float, ...] = (0.0,) * 6  # low-pass cutoff on Q per channel [rad/s], 0: off
    max_gain: tuple[float, ...] = (math.inf,) * 6  # cap on rho_j^2 / delta_j per channel [1/s]
    leakage: str = "none"  # one of LEAKAGE: none (thesis), sigma, e
    leakage_gain: tuple[float, ...] = (0.0,) * 6  # sigma [unit of Q] or nu [1/unit of rho]


class AdaptiveTerm:
    """The rejection term u2 of the adaptive law, holding rho_hat.

    Parameters
    ----------
    model : ControlModel
        Needed by the scalar form for ||M^-1(q)||.
    options : AdaptiveOptions
    """

    def __init__(self, model: ControlModel, options: AdaptiveOptions) -> None:
        self.model = model
        self.options = options
        self.reset()

    def reset(self) -> None:
        n = 6 if self.options.per_channel else 1
        self.rho_hat = [self.options.rho0] * n
        self._t_prev: float | None = None
        self._t_delta0: float | None = None
        self._segment: int | None = None
        self._minv_norm = 1.0
        self._q_f: list[float] | None = None
        self._t_filter: float | None = None

    def _filtered(self, t: float, q_err: Vec6) -> Vec6:
        """Q through the per-channel first-order low-pass (identity where the cutoff is 0)."""
        w = self.options.q_filter
        if not any(w):
            return q_err
        if self._q_f is None or self._t_filter is None:
            self._q_f = [float(x) for x in q_err]
        else:
            dt = min(max(t - self._t_filter, 0.0), _MAX_DT)
            qf = self._q_f
            for j in range(6):
                if w[j] > 0.0:
                    qf[j] += (1.0 - math.exp(-w[j] * dt)) * (q_err[j] - qf[j])
                else:
                    qf[j] = q_err[j]
        self._t_filter = t
        return list(self._q_f)

    def delta(self, t: float) -> float:
        o = self.options
        t0 = self._t_delta0 if self._t_delta0 is not None else 0.0
        return max(o.delta0 * math.exp(-o.delta_decay * (t - t0)), o.delta_floor)

    def u2(self, t: float, q_err: Vec6, q: Vec6, segment: int) -> Vec6:
        o = self.options
        if self._t_delta0 is None:
            self._t_delta0 = 0.0
        if segment != self._segment:
            if o.reset_delta_on_segment and self._segment is not None:
                self._t_delta0 = t
            self._segment = segment
        delta = self.delta(t)
        q_err = self._filtered(t, q_err)
        if o.per_channel:
            out = [0.0] * 6
            for j in range(6):
                rho = self.rho_hat[j]
                x = q_err[j]
                den = rho * abs(x) + max(delta, rho * rho / o.max_gain[j])
                out[j] = -rho * rho * x / den if den > 0.0 else 0.0
            return out
        minv = self.model.inv_mass_norm(q)
        self._minv_norm = minv
        rho = self.rho_hat[0]
        qn = math.sqrt(sum(x * x for x in q_err))
        k2 = rho * rho * minv * minv
        k = k2 / (rho * qn * minv + max(delta, k2 / o.max_gain[0]))
        return [-k * x for x in q_err]

    def adapt(self, t: float, q_err: Vec6, q: Vec6, saturated: bool,
              on_ground: bool = False) -> None:
        o = self.options
        dt = 0.0 if self._t_prev is None else min(max(t - self._t_prev, 0.0), _MAX_DT)
        self._t_prev = t
        if dt == 0.0 or on_ground or (saturated and o.freeze_on_saturation):
            return
        if self._q_f is not None:
            q_err = self._q_f  # the Q_f that u2 used this step
        if o.per_channel:
            for j in range(6):
                self.rho_hat[j] = self._step(j, abs(q_err[j]), dt)
            return
        qn = math.sqrt(sum(x * x for x in q_err))
        self.rho_hat[0] = self._step(0, qn * self._minv_norm, dt)

    def _step(self, j: int, x: float, dt: float) -> float:
        """One Euler step of (4.49) with the leakage for channel ``j``, projected into
        [0, rho_max_j]; ``x`` is |Q_j| (per channel) or ||Q|| ||M^-1|| (scalar)."""
        o = self.options
        rho, gain = self.rho_hat[j], o.leakage_gain[j]
        grow = x if x > o.dead_zone else 0.0
        if o.leakage == "sigma":
            rate = o.gamma * (grow - gain * (rho - o.rho0))
        elif o.leakage == "e":
            rate = o.gamma * grow * (1.0 - gain * (rho - o.rho0))
        else:
            rate = o.gamma * grow  # (4.49)
        return min(max(rho + rate * dt, 0.0), o.rho_max[j])

    def estimate(self) -> tuple[float, ...]:
        return tuple(self.rho_hat)


def sigma_settling_factor(sigma: float, l2: float, max_gain: float) -> float:
    """rho_j / D_j where the sigma-modified estimate settles under a constant disturbance.

    Parameters
    ----------
    sigma : float
        Leakage gain sigma_j [unit of Q], > 0.
    l2 : float
        The channel's L2 gain [1/s].
    max_gain : float
        The channel's boundary-layer gain cap G_j [1/s] (``max_gain``; inf: no cap).

    Returns
    -------
    float
        f_j = 1 / (sigma (L2 + G / (1 + sigma G))), exact in the gain-capped boundary layer
        with rho0 = 0 (module docstring); with no cap, G / (1 + sigma G) -> 1 / sigma.
    """
    capped = 1.0 / sigma if math.isinf(max_gain) else max_gain / (1.0 + sigma * max_gain)
    return 1.0 / (sigma * (l2 + capped))


def sigma_for_factor(factor: float, l2: float, max_gain: float) -> float:
    """The sigma_j whose estimate settles at ``factor`` times a constant disturbance bound.

    Inverse of :func:`sigma_settling_factor`: the positive root of
    f L2 G s^2 + (f L2 + f G - G) s - 1 = 0.

    Parameters
    ----------
    factor : float
        Wanted rho_j / D_j, > 0.
    l2, max_gain : float
        As in :func:`sigma_settling_factor`; ``max_gain`` must be finite (without a cap the
        estimate does not settle in proportion to the bound).
    """
    if not (factor > 0.0 and math.isfinite(max_gain) and max_gain > 0.0 and l2 > 0.0):
        raise ValueError("sigma_for_factor needs factor, l2 > 0 and a finite max_gain > 0")
    a = factor * l2 * max_gain
    b = factor * (l2 + max_gain) - max_gain
    return (-b + math.sqrt(b * b + 4.0 * a)) / (2.0 * a)
