"""The loss-of-control abort: when tracking is lost for good, stop flying the mission.

The control law assumes small errors about a feasible reference; a vehicle that tumbles (a
reference near the Euler singularity, a disturbance beyond the actuators) only gets worse under
it. :class:`LossOfControl` watches each control step and declares an abort when

* the attitude error norm stays above ``attitude_error_deg`` or the position error norm above
  ``position_error_m`` for ``error_hold_s``, or
* the allocation stays saturated (it had to degrade the wanted wrench) for ``saturation_hold_s``.

The action is one of the SITL's offboard-loss failsafe actions (PX4 COM_OBL_RC_ACT):
``hold-trim`` (open-loop level hover trim, thrust ramped down, as the telemetry-loss failsafe;
then a disarm at touchdown, never on a timer), ``land`` (the flight controller's own
AUTO.LAND, which disarms on touchdown) or ``disarm`` (forced disarm at once: thrust cut). A
mission's ``abort:`` block sets them (:func:`abort_config`); ``enabled: false`` there is the
one way to switch the abort off, and the run says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.config import Section

# as the SITL's offboard-loss actions (sitl.flight_controller.failsafe_config.FAILSAFE_ACTIONS)
ABORT_ACTIONS = ("hold-trim", "land", "disarm")


@dataclass(frozen=True)
class AbortConfig:
    """Loss-of-control bounds and the action once they are exceeded."""

    enabled: bool = True
    attitude_error_deg: float = 30.0  # deg, attitude error norm bound
    position_error_m: float = 2.0  # m, position error norm bound
    error_hold_s: float = 0.5  # s (state time) beyond either bound before aborting
    saturation_hold_s: float = 2.0  # s (state time) of continuous allocation saturation
    action: str = "hold-trim"  # one of ABORT_ACTIONS


def abort_config(sec: Section) -> AbortConfig:
    """Read and validate a mission's ``abort:`` block (errors name the field)."""
    d = AbortConfig()
    cfg = AbortConfig(
        enabled=sec.boolean("enabled", d.enabled),
        attitude_error_deg=sec.number("attitude_error_deg", d.attitude_error_deg,
                                      positive=True, maximum=180.0),
        position_error_m=sec.number("position_error_m", d.position_error_m, positive=True,
                                    maximum=100.0),
        error_hold_s=sec.number("error_hold_s", d.error_hold_s, positive=True, maximum=10.0),
        saturation_hold_s=sec.number("saturation_hold_s", d.saturation_hold_s, positive=True,
                                     maximum=60.0),
        action=sec.string("action", d.action, choices=ABORT_ACTIONS),
    )
    sec.done()
    return cfg


class LossOfControl:
    """Declares loss of control from the control steps' errors and saturation.

    Parameters
    ----------
    config : AbortConfig
    """

    def __init__(self, config: AbortConfig) -> None:
        self.config = config
        self._error_since: float | None = None  # s, first step beyond a bound
        self._saturated_since: float | None = None  # s, first step of a saturated run

    def update(self, t: float, error: tuple[float, ...], saturated: bool) -> str | None:
        """Take one control step; return why control is lost, or None.

        Parameters
        ----------
        t : float
            State time [s].
        error : tuple of float
            Tracking error of the step, ``(roll, pitch, yaw [rad], x, y, z [m])``.
        saturated : bool
            The allocation degraded the wanted wrench in this step.
        """
        cfg = self.config
        if not cfg.enabled:
            return None
        att = math.degrees(math.sqrt(sum(e * e for e in error[:3])))
        pos = math.sqrt(sum(e * e for e in error[3:6]))
        beyond = not (att <= cfg.attitude_error_deg and pos <= cfg.position_error_m)  # NaN too
        self._error_since = (self._error_since if self._error_since is not None else t) \
            if beyond else None
        self._saturated_since = (self._saturated_since if self._saturated_since is not None
                                 else t) if saturated else None
        if self._error_since is not None and t - self._error_since >= cfg.error_hold_s:
            return (f"loss of control: error {att:.0f} deg / {pos:.2f} m, beyond the bounds "
                    f"{cfg.attitude_error_deg:g} deg / {cfg.position_error_m:g} m since t = "
                    f"{self._error_since:.2f} s")
        if self._saturated_since is not None and \
                t - self._saturated_since >= cfg.saturation_hold_s:
            return (f"loss of control: allocation saturated since t = "
                    f"{self._saturated_since:.2f} s")
        return None
