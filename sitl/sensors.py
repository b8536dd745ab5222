"""Sensor model of what the SITL publishes: Gaussian noise, constant bias and latency.

Each truth sample handed to :meth:`Sensors.measure` is corrupted once (noise + bias) and
queued; the value returned is the newest queued sample at least ``latency_s`` old, so the
latency resolution is the period at which :meth:`Sensors.measure` is called (call it every
physics step for an exact delay). The returned state keeps the time of its truth sample.

The noise is drawn from the generator in blocks of :data:`NOISE_BLOCK` samples and applied
with float arithmetic: the same numbers, in the same order, as one ``standard_normal(12)`` per
sample (numpy's Generator fills a block from the same stream), without a numpy call per sample.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from autopilot.frames import wrap_angle
from autopilot.types import VehicleState
from sitl.scenario import SensorConfig

_EPS_T = 1e-9  # s, tolerance when comparing sample ages
NOISE_BLOCK = 256  # samples of 12 noise values drawn from the generator at once


class Sensors:
    """Noisy, biased, delayed measurement of the plant's truth state.

    Parameters
    ----------
    config : SensorConfig
        Noise standard deviations, biases and latency.
    rng : numpy.random.Generator
        Seeded source of the noise; the same seed gives the same measurements.
    """

    def __init__(self, config: SensorConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.rng = rng
        c = config
        # attitude, rates, position, velocity; 3 each
        self._std = np.repeat([c.attitude_noise_rad, c.rate_noise_rad_s, c.position_noise_m,
                               c.velocity_noise_m_s], 3).tolist()
        self._bias = np.concatenate([c.attitude_bias_rad, c.rate_bias_rad_s, c.position_bias_m,
                                     c.velocity_bias_m_s]).astype(float).tolist()
        self.noisy = any(sd > 0.0 for sd in self._std)
        self._noise: list[float] = []  # drawn, not yet used standard normals
        self._next = 0  # index of the next unused value in _noise
        self._queue: deque[VehicleState] = deque()

    def _error(self) -> list[float]:
        """Bias plus one sample of noise: 12 values in the order of ``_std``."""
        if not self.noisy:
            return self._bias
        if self._next >= len(self._noise):
            self._noise = self.rng.standard_normal(12 * NOISE_BLOCK).tolist()
            self._next = 0
        i = self._next
        self._next = i + 12
        z = self._noise[i:i + 12]
        return [b + sd * n for b, sd, n in zip(self._bias, self._std, z, strict=True)]

    def corrupt(self, truth: VehicleState) -> VehicleState:
        """Add bias and one draw of noise to a truth state (no latency)."""
        e = self._error()
        a, r, p, v = truth.attitude, truth.rates, truth.position, truth.velocity
        return VehicleState(
            t=truth.t,
            position=(p[0] + e[6], p[1] + e[7], p[2] + e[8]),
            velocity=(v[0] + e[9], v[1] + e[10], v[2] + e[11]),
            attitude=(wrap_angle(a[0] + e[0]), wrap_angle(a[1] + e[1]), wrap_angle(a[2] + e[2])),
            rates=(r[0] + e[3], r[1] + e[4], r[2] + e[5]),
        )

    def measure(self, truth: VehicleState) -> VehicleState:
        """Corrupt and queue a truth sample; return the newest sample at least latency old.

        Parameters
        ----------
        truth : VehicleState
            Current truth (its ``t`` is the current time), e.g.
            :meth:`sitl.plant.Plant.vehicle_state`.

        Returns
        -------
        VehicleState
            The delayed measurement (the oldest sample while the queue is younger than the
            latency), with the time of its truth sample.
        """
        self._queue.append(self.corrupt(truth))
        due = truth.t - self.config.latency_s + _EPS_T
        queue = self._queue
        while len(queue) > 1 and queue[1].t <= due:
            queue.popleft()
        return queue[0]

    def reset(self) -> None:
        """Forget queued samples (e.g. after the plant is reset)."""
        self._queue.clear()

