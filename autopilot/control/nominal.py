"""The nominal law (4.18): exact tracking without disturbance, u2 = 0."""

from __future__ import annotations

from autopilot.types import Vec6

_ZERO6 = [0.0] * 6


class StaticTerm:
    """A rejection term without adaptive state (the shared no-op half of the interface)."""

    def adapt(self, t: float, q_err: Vec6, q: Vec6, saturated: bool,
              on_ground: bool = False) -> None:
        return None

    def estimate(self) -> tuple[float, ...]:
        return ()

    def reset(self) -> None:
        return None


class NominalTerm(StaticTerm):
    """u2 = 0: Q' = -L2 Q, so e -> 0 exponentially when d = 0."""

    def u2(self, t: float, q_err: Vec6, q: Vec6, segment: int) -> Vec6:
        return _ZERO6
