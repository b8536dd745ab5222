"""Sensor model of what the SITL publishes: Gaussian noise, constant bias and latency.

Each truth sample handed to :meth:`Sensors.measure` is corrupted once (noise + bias) and
queued; the value returned is the newest queued sample at least ``latency_s`` old, so the
latency resolution is the period at which :meth:`Sensors.measure` is called (call it every
physics step for an exact delay). The returned state keeps the time of its truth sample.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from autopilot.frames import wrap_angle
from autopilot.types import VehicleState
from sitl.scenario import SensorConfig

_EPS_T = 1e-9  # s, tolerance when comparing sample ages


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
        self._std = np.repeat([c.attitude_noise_rad, c.rate_noise_rad_s, c.position_noise_m,
                               c.velocity_noise_m_s], 3)
        self._bias = np.concatenate([c.attitude_bias_rad, c.rate_bias_rad_s, c.position_bias_m,
                                     c.velocity_bias_m_s])
        self.noisy = bool(np.any(self._std > 0.0))
        self._queue: deque[VehicleState] = deque()

    def corrupt(self, truth: VehicleState) -> VehicleState:
        """Add bias and one draw of noise to a truth state (no latency)."""
        e = self._bias + self._std * self.rng.standard_normal(12) if self.noisy else self._bias
        a = truth.attitude
        return VehicleState(
            t=truth.t,
            position=_add(truth.position, e[6:9]),
            velocity=_add(truth.velocity, e[9:12]),
            attitude=(wrap_angle(a[0] + e[0]), wrap_angle(a[1] + e[1]), wrap_angle(a[2] + e[2])),
            rates=_add(truth.rates, e[3:6]),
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


def _add(v: tuple[float, float, float], e: np.ndarray) -> tuple[float, float, float]:
    return (v[0] + float(e[0]), v[1] + float(e[1]), v[2] + float(e[2]))
