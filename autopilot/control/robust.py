"""The robust law (4.26), (4.31): u2 = -eps Q for a known bound ||M^-1 d|| <= rho.

With V = Q^T Q / 2, V' <= -lambda_min(L2) ||Q||^2 - eps ||Q||^2 + rho ||Q||
<= -lambda_min(L2) ||Q||^2 + rho^2 / (4 eps), negative outside the ball
||Q|| <= r = rho / (2 sqrt(lambda_min(L2) eps)) (4.35). We pick eps from the wanted r.
"""

from __future__ import annotations

from autopilot.control.nominal import StaticTerm
from autopilot.types import Vec6


def robust_gain(rho: float, ultimate_bound: float, l2_min: float) -> float:
    """eps = rho^2 / (4 lambda_min(L2) r^2): the gain whose ultimate bound on ||Q|| is r."""
    return rho * rho / (4.0 * l2_min * ultimate_bound * ultimate_bound)


class RobustTerm(StaticTerm):
    """u2 = -eps Q (4.31).

    Parameters
    ----------
    rho : float
        Known bound on ||M^-1 d|| [rad/s^2 and m/s^2 mixed, as in the thesis].
    ultimate_bound : float
        Wanted ultimate bound r on ||Q||.
    l2_min : float
        Smallest diagonal entry of L2 [1/s].
    """

    def __init__(self, rho: float, ultimate_bound: float, l2_min: float) -> None:
        self.rho = rho
        self.ultimate_bound = ultimate_bound
        self.eps = robust_gain(rho, ultimate_bound, l2_min)

    def u2(self, t: float, q_err: Vec6, q: Vec6, segment: int) -> Vec6:
        eps = self.eps
        return [-eps * x for x in q_err]
