"""The plant's environment: wind (mean, gusts, Dryden turbulence) and the disturbance d(t).

Both are evaluated once per physics step and held over it (zero-order hold): they vary slowly
compared with the 1 ms step. All vectors are NED except the disturbance torque (body FRD).
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.types import ZERO3, Vec3
from sitl.scenario import DisturbanceConfig, WindConfig

_NOISE_BLOCK = 4096  # white-noise samples drawn at once (one draw per step is slow)
_SQRT3 = math.sqrt(3.0)


class Disturbance:
    """Generalized wrench d(t) of thesis (3.49): d_j = a_j sin(w_j t + phi_j) for
    start_s <= t < stop_s, zero outside.

    Parameters
    ----------
    config : DisturbanceConfig
        Amplitudes (torque N m body FRD, force N NED), frequencies and phases.
    enabled : bool
        False makes :meth:`wrench` return zeros.
    """

    def __init__(self, config: DisturbanceConfig, enabled: bool = True) -> None:
        self.config = config
        amplitudes = tuple(config.torque_n_m) + tuple(config.force_n)
        self._terms = tuple(
            (j, a, w, p)
            for j, (a, w, p) in enumerate(zip(amplitudes, config.frequency_rad_s,
                                              config.phase_rad, strict=True))
            if enabled and a != 0.0
        )

    @property
    def active(self) -> bool:
        """True when some axis has a nonzero amplitude."""
        return bool(self._terms)

    def wrench(self, t: float) -> tuple[Vec3, Vec3]:
        """Disturbance at time ``t`` [s]: (torque N m body FRD, force N NED)."""
        d = [0.0] * 6
        if not self.config.start_s <= t < self.config.stop_s:
            return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        sin = math.sin
        for j, a, w, p in self._terms:
            d[j] = a * sin(w * t + p)
        return (d[0], d[1], d[2]), (d[3], d[4], d[5])


class Wind:
    """Wind velocity in NED: mean + 1-cosine gusts + Dryden turbulence.

    The Dryden shaping filters (MIL-F-8785C) are driven by white noise of unit spectral
    density: H_u = sigma_u sqrt(2 tau_u) / (1 + tau_u s) on the north axis and
    H = sigma sqrt(tau) (1 + sqrt(3) tau s) / (1 + tau s)^2 on east and down, tau = L / V,
    scaled so each axis has standard deviation sigma.

    Parameters
    ----------
    config : WindConfig
        Mean, gusts and turbulence settings.
    dt : float
        Step of :meth:`step` [s].
    rng : numpy.random.Generator
        Source of the turbulence noise.
    enabled : bool
        False makes the wind zero.
    """

    def __init__(self, config: WindConfig, dt: float, rng: np.random.Generator,
                 enabled: bool = True) -> None:
        self.config = config
        self.dt = dt
        self.rng = rng
        self.enabled = enabled
        self.mean: Vec3 = config.mean_m_s if enabled else ZERO3
        self.gusts = config.gusts if enabled else ()
        turb = config.turbulence
        self.turbulent = enabled and any(s > 0.0 for s in turb.sigma_m_s)
        airspeed = turb.airspeed_m_s
        if airspeed is None:
            airspeed = max(math.hypot(*config.mean_m_s), 1.0)
        self.time_constants = tuple(length / airspeed for length in turb.length_m)  # s
        self._decay = tuple(math.exp(-dt / tau) for tau in self.time_constants)
        # output gains for unit-PSD white noise, sampled with variance 1/dt
        tu, tv, tw = self.time_constants
        su, sv, sw = turb.sigma_m_s
        self._gain = (su * math.sqrt(2.0 * tu), sv * math.sqrt(tv), sw * math.sqrt(tw))
        self._lag = [0.0] * 5  # filter states: u, v1, v2, w1, w2
        self._noise: list[list[float]] = []
        self._k = 0
        self.turbulence: Vec3 = ZERO3  # m/s, NED, current turbulence component
        self.value: Vec3 = self.mean  # m/s, NED, current total wind
        if self.turbulent:
            self._start_stationary()

    def _start_stationary(self) -> None:
        """Draw the filter states from their stationary distribution (no start-up transient)."""
        tu, tv, tw = self.time_constants
        n = self.rng.standard_normal(5).tolist()
        # stationary variances of the unit-PSD lag chain x1 = w/(1+tau s), x2 = x1/(1+tau s)
        self._lag[0] = n[0] * math.sqrt(1.0 / (2.0 * tu))
        for i, tau in ((1, tv), (3, tw)):
            var1, var2, cov = 1.0 / (2.0 * tau), 1.0 / (4.0 * tau), 1.0 / (4.0 * tau)
            x1 = n[i] * math.sqrt(var1)
            cond = var2 - cov * cov / var1
            self._lag[i] = x1
            self._lag[i + 1] = cov / var1 * x1 + n[i + 1] * math.sqrt(cond)
        self.turbulence = self._output()
        self.value = self.at(0.0)

    def _output(self) -> Vec3:
        x = self._lag
        gu, gv, gw = self._gain
        return (gu * x[0],
                gv * (x[2] + _SQRT3 * (x[1] - x[2])),
                gw * (x[4] + _SQRT3 * (x[3] - x[4])))

    def gust(self, t: float) -> Vec3:
        """Sum of the 1-cosine gusts at time ``t`` [s], m/s NED."""
        gx = gy = gz = 0.0
        for g in self.gusts:
            phase = (t - g.start_s) / g.duration_s
            if 0.0 <= phase <= 1.0:
                k = 0.5 * (1.0 - math.cos(2.0 * math.pi * phase))
                ax, ay, az = g.amplitude_m_s
                gx += k * ax
                gy += k * ay
                gz += k * az
        return (gx, gy, gz)

    def at(self, t: float) -> Vec3:
        """Wind at time ``t`` with the current turbulence sample, m/s NED (no state change)."""
        mx, my, mz = self.mean
        tx, ty, tz = self.turbulence
        if self.gusts:
            gx, gy, gz = self.gust(t)
            return (mx + gx + tx, my + gy + ty, mz + gz + tz)
        return (mx + tx, my + ty, mz + tz)

    def step(self, t: float) -> Vec3:
        """Advance the turbulence by one ``dt`` and return the wind at ``t`` [s], m/s NED."""
        if self.turbulent:
            if self._k >= len(self._noise):
                # Python floats: numpy scalars would slow every later operation
                self._noise = (self.rng.standard_normal((_NOISE_BLOCK, 3))
                               / math.sqrt(self.dt)).tolist()
                self._k = 0
            nu, nv, nw = self._noise[self._k]
            self._k += 1
            du, dv, dw = self._decay
            x = self._lag
            # exact discretisation of each first-order lag under a held input
            x[0] = du * x[0] + (1.0 - du) * nu
            x[2] = dv * x[2] + (1.0 - dv) * x[1]
            x[1] = dv * x[1] + (1.0 - dv) * nv
            x[4] = dw * x[4] + (1.0 - dw) * x[3]
            x[3] = dw * x[3] + (1.0 - dw) * nw
            self.turbulence = self._output()
        self.value = self.at(t)
        return self.value
