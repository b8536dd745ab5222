"""The settings of the SITL's offboard-loss failsafe, pre-arm check and lockstep.

:class:`FailsafeConfig` is the one owner of these settings: the mission's ``sim.failsafe``
block (:mod:`sitl.scenario`) and the ``python -m sitl`` flags fill it in, the flight
controller (:mod:`sitl.flight_controller.failsafe`) acts on them. It imports nothing of the
simulator, so the scenario can import it without a circle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

FAILSAFE_ACTIONS = ("disarm", "hold-trim", "land")
# The value of PX4's COM_OBL_RC_ACT nearest to each action (src/modules/commander/
# commander_params.c, PARAM_DEFINE_INT32(COM_OBL_RC_ACT): 0 Position, 4 Land; v1.14 and newer
# add 5 Hold and 7 Disarm). "hold-trim" is an open-loop level trim, PX4's Hold a position hold.
PX4_OBL_RC_ACT = {"disarm": 7, "hold-trim": 5, "land": 4}
MAX_OFFBOARD_LOSS_TIMEOUT_S = 10.0  # s: the failsafe cannot be switched off by a value

@dataclass(frozen=True)
class FailsafeConfig:
    """Failsafe, pre-arm and lockstep settings of the SITL (PX4 parameter in brackets)."""

    offboard_loss_timeout_s: float = 0.5  # s sim time (COM_OF_LOSS_T)
    action: str = "disarm"  # one of FAILSAFE_ACTIONS (COM_OBL_RC_ACT)
    max_arm_tilt_deg: float = 20.0  # deg, pre-arm level check
    land_descent_m_s: float = 0.7  # m/s, descent rate of the ``land`` action
    lockstep_timeout_s: float = 1.0  # s wall, silence before real-time pacing
    lockstep_resend_s: float = 0.05  # s wall without a tick before the state is re-sent

    def __post_init__(self) -> None:
        if self.action not in FAILSAFE_ACTIONS:
            raise ValueError(f"failsafe action must be one of {', '.join(FAILSAFE_ACTIONS)}")
        for name in ("offboard_loss_timeout_s", "lockstep_timeout_s", "land_descent_m_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0, got {value}")
        if self.offboard_loss_timeout_s > MAX_OFFBOARD_LOSS_TIMEOUT_S:  # a huge one is none
            raise ValueError(f"offboard_loss_timeout_s must be <= "
                             f"{MAX_OFFBOARD_LOSS_TIMEOUT_S:g}, got {self.offboard_loss_timeout_s}")
        if not 0 < self.max_arm_tilt_deg <= 90:
            raise ValueError("max_arm_tilt_deg must lie within 0..90")
