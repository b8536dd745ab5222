"""Signal filters of the control laws: first-order low-pass per channel.

The thesis laws act on measured q and q'. Measurement noise goes through the gains straight
into the actuators: on this vehicle the lateral tilts, which carry the weak pitch torque, were
commanded with a 1945 deg/s RMS rate against a 300 deg/s servo (``pitch_hover_30_disturbed``).
A first-order low-pass of the commanded acceleration nu (4.18) on the channels those tilts
serve (pitch and translation), with its cutoff well above the closed-loop bandwidth (L ~ 4-8
1/s, about 1 Hz), keeps the tracking and takes the chatter out (see the README, "Commands the
servos can follow"). It is not part of the
thesis's Lyapunov argument; off (0 Hz) it leaves the thesis laws exact.
"""

from __future__ import annotations

import math
from collections.abc import Sequence


class LowPass:
    """First-order low-pass y' = 2 pi f (x - y) per channel, exact for inputs held over a step.

    Parameters
    ----------
    cutoff_hz : sequence of float
        Cutoff per channel [Hz]; 0 passes that channel through unchanged.
    """

    def __init__(self, cutoff_hz: Sequence[float]) -> None:
        self.omega = [2.0 * math.pi * f for f in cutoff_hz]  # rad/s
        self.active = any(w > 0.0 for w in self.omega)
        self._y: list[float] | None = None
        self._t = 0.0
        self._gains: tuple[float, list[float]] = (0.0, [])  # (dt, 1 - e^(-w dt)): fixed rate

    def reset(self) -> None:
        """Forget the state: the next input passes unchanged."""
        self._y = None

    def update(self, t: float, x: Sequence[float]) -> list[float]:
        """Filter the sample ``x`` taken at time ``t`` [s]; returns the filtered values.

        The first sample after a reset initialises the state. A step of zero or negative
        length (a repeated or reordered state) leaves the output where it is.
        """
        if not self.active:
            return list(x)
        y = self._y
        if y is None:
            self._y, self._t = list(x), t
            return list(x)
        dt = t - self._t
        if dt > 0.0:
            self._t = t
            if dt != self._gains[0]:
                self._gains = (dt, [1.0 if w == 0.0 else 1.0 - math.exp(-w * dt)
                                    for w in self.omega])
            for i, k in enumerate(self._gains[1]):
                y[i] = x[i] if k == 1.0 else y[i] + k * (x[i] - y[i])
        return list(y)
