"""PX4's Commander in small, per version: arming checks with PX4's texts and results, the
OFFBOARD switch rule, and the GCS link ([rule] ids: docs/firmware/px4.md).

Both versions answer a refused arming or mode switch with TEMPORARILY_REJECTED
(``Commander::handle_command``: ``arming_res == TRANSITION_DENIED``), a refused disarm in the
air too ("Disarming denied: not landed", ``Commander::disarm``); OFFBOARD without a fresh
offboard signal is refused with ``printRejectMode``'s "Switching to Offboard is currently not
available" [PX4-ARM-1, PX4-ARM-2, PX4-ARM-3]. The landed, level and active-failsafe checks are
the SITL's own (as in :class:`~sitl.flight_controller.commander.Commander`), worded per version
[PX4-ARM-8].

* v1.13 (``PreFlightCheck/checks/preArmCheck.cpp`` ``Commander::preArmCheck``): manual
  control is required only in manual modes, so OFFBOARD arms without RC or GCS; texts
  "Arming denied! ...". [PX4-ARM-4]
* v1.13 RC loss in OFFBOARD (``state_machine_helper.cpp`` ``set_nav_state``): the switch is
  accepted on the offboard signal alone (``main_state_transition``), but with ``rc_signal_lost``
  (always: the SITL's PX4 has no RC, ``Commander::Commander`` marks it lost until found) and
  COM_RCL_EXCEPT without bit 2 the navigation state, which HEARTBEAT reports and the outputs
  follow, is the NAV_RCL_ACT action: the companion's commands are not applied. Armed, PX4 says
  "Failsafe enabled: No manual control stick input". [PX4-RC-1, PX4-RC-2, PX4-RC-3]
* v1.14 (``HealthAndArmingChecks``): failing checks report their own text, then
  ``Commander::arm`` "Arming denied: Resolve system health failures first".
  ``checks/modeCheck.cpp``: "No offboard signal" (PX4 sends it as an EVENT; the SITL as
  STATUSTEXT, so a MAVLink-only companion can name it). ``checks/rcAndDataLinkCheck.cpp``: no
  RC (COM_RC_IN_MODE != 4 "stick input disabled": the SITL has no RC) or NAV_DLL_ACT > 0
  makes a GCS link required: "Preflight Fail: No connection to the ground control station".
  [PX4-ARM-5, PX4-ARM-6]

PX4 sends texts longer than STATUSTEXT's 50 characters in chunks (``id``, ``chunk_seq``);
so does the SITL's :class:`~sitl.flight_controller.reporting.Reporter` for every personality
[PX4-ARM-7].
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from autopilot.wire.endpoint import mavlink
from autopilot.wire.protocol import (
    FORCE_ARM_DISARM,
    PX4_AUTO_LAND,
    PX4_MAIN_AUTO,
)
from sitl.clock import SimClock
from sitl.flight_controller.commander import Commander
from sitl.flight_controller.modes import decode_mode_request
from sitl.flight_controller.params import ParameterTable
from sitl.flight_controller.px4_params import RC_DISABLED, RCL_EXCEPT_OFFBOARD

M = mavlink
REJECTED = M.MAV_RESULT_TEMPORARILY_REJECTED
NO_OFFBOARD_SIGNAL = "No offboard signal"
NO_GCS = "Preflight Fail: No connection to the ground control station"
RESOLVE_FIRST = "Arming denied: Resolve system health failures first"
OFFBOARD_UNAVAILABLE = "Switching to Offboard is currently not available"
NO_RC_FAILSAFE = "Failsafe enabled: No manual control stick input"  # enable_failsafe, no_rc
# NAV_RCL_ACT values whose action is a navigation mode (link_loss_actions_t): Hold 1, Return 2,
# Land 3. Without a global position (the SITL has none) set_link_loss_nav_state falls through
# Return and Hold to AUTO_LAND on the local position [PX4-RC-3]
RCL_ACT_MODES = {1: (PX4_MAIN_AUTO, PX4_AUTO_LAND), 2: (PX4_MAIN_AUTO, PX4_AUTO_LAND),
                 3: (PX4_MAIN_AUTO, PX4_AUTO_LAND)}


class GcsLink:
    """``Commander::dataLinkCheck``: only a HEARTBEAT of MAV_TYPE_GCS is a GCS connection (an
    onboard controller's is not); lost COM_DL_LOSS_T after the last one, lost at boot."""

    def __init__(self, clock: SimClock) -> None:
        self.clock = clock
        self.last_step: int | None = None  # physics step of the last GCS heartbeat
        self.loss_s = 10.0  # s, COM_DL_LOSS_T

    def heartbeat(self, msg: Any) -> None:
        """Any HEARTBEAT received; a GCS's refreshes the link."""
        if msg.type == M.MAV_TYPE_GCS:
            self.last_step = self.clock.step

    def connected(self) -> bool:
        """True while a GCS heartbeat is younger than COM_DL_LOSS_T."""
        return (self.last_step is not None
                and self.clock.step - self.last_step < self.clock.steps(self.loss_s))


class Px4Commander(Commander):
    """Arming and mode switches with PX4's results and texts; the checks per version.

    The personality sets :attr:`params`, :attr:`gcs` and :attr:`after_change` (called after
    every change of arming or mode, to recompute its outputs).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.params = ParameterTable()
        self.gcs = GcsLink(self.clock)
        self.after_change: Callable[[], None] = lambda: None

    def text(self, text: str, severity: int = M.MAV_SEVERITY_CRITICAL) -> None:
        """A STATUSTEXT on every link (chunked by the reporter when over 50 characters)."""
        self.reporter.statustext(severity, text)

    def arming_failures(self) -> list[str]:
        """The STATUSTEXTs of a refused arming, in PX4's order; empty when it may arm."""
        raise NotImplementedError

    def offboard_signal(self) -> bool:
        """True while the offboard signal is fresh (COM_OF_LOSS_T)."""
        return self.stream.fresh(self.clock.step)

    def arm_disarm(self, arm: float, force: float) -> int:
        forced = force == FORCE_ARM_DISARM
        if arm == 1 and not self.status.armed and not forced:
            texts = self.arming_failures()
            if texts:
                for t in texts:
                    self.text(t)
                return REJECTED
            result = super().arm_disarm(arm, FORCE_ARM_DISARM)
        elif arm == 0 and self.status.armed and not forced and not self.plant.on_ground:
            self.text("Disarming denied: not landed")
            return REJECTED
        else:
            result = super().arm_disarm(arm, force)
        self.after_change()
        return result

    def set_mode(self, base: float, main: float, sub: float) -> int:
        mode, _ = decode_mode_request(base, main, sub)
        if mode is not None and mode.offboard and not self.offboard_signal():
            self.text(OFFBOARD_UNAVAILABLE)
            return REJECTED
        result = super().set_mode(base, main, sub)
        self.after_change()
        return result


class Px4v113Commander(Px4Commander):
    """v1.13: "Arming denied! ..." and no RC or GCS requirement to arm in OFFBOARD; without RC
    OFFBOARD needs COM_RCL_EXCEPT bit 2, else the RC-loss action flies [PX4-RC-1]."""

    def rc_loss_in_offboard(self) -> bool:
        """True when OFFBOARD would take the RC-loss failsafe: no RC (the SITL's PX4 never has
        one) and no Offboard bit in COM_RCL_EXCEPT (``set_nav_state``) [PX4-RC-1]."""
        return not int(self.params["COM_RCL_EXCEPT"]) & RCL_EXCEPT_OFFBOARD

    def set_mode(self, base: float, main: float, sub: float) -> int:
        mode, _ = decode_mode_request(base, main, sub)
        if mode is None or not mode.offboard or not self.offboard_signal() or \
                not self.rc_loss_in_offboard():
            return super().set_mode(base, main, sub)
        # main_state_transition accepts OFFBOARD; set_nav_state flies NAV_RCL_ACT [PX4-RC-2]
        if self.status.armed:
            self.text(NO_RC_FAILSAFE)
        action = int(self.params["NAV_RCL_ACT"])
        fallback = RCL_ACT_MODES.get(action)
        if fallback is None:
            # Terminate (5) and Lockdown (6) stop the outputs; the mode is left as it is
            if self.status.armed:
                self.disarm(f"RC loss action {action}: outputs stopped",
                            M.MAV_SEVERITY_CRITICAL)
                self.announce()
                self.after_change()
            return M.MAV_RESULT_ACCEPTED
        result = super().set_mode(base, *fallback)
        return M.MAV_RESULT_ACCEPTED if result == M.MAV_RESULT_ACCEPTED else result

    def arming_failures(self) -> list[str]:
        reason = self.sitl_failure()
        if reason is None and self.status.mode.offboard and not self.offboard_signal():
            reason = "offboard signal lost"
        return [] if reason is None else [f"Arming denied! {reason}"]


class Px4v114Commander(Px4Commander):
    """v1.14: the health checks' texts, then "Arming denied: Resolve system health failures
    first"."""

    def arming_failures(self) -> list[str]:
        texts = []
        reason = self.sitl_failure()
        if reason is not None:
            texts.append(f"Arming denied: {reason}")
        if self.status.mode.offboard and not self.offboard_signal():
            texts.append(NO_OFFBOARD_SIGNAL)
        rc_lost = int(self.params["COM_RC_IN_MODE"]) != RC_DISABLED
        if not self.gcs.connected() and (rc_lost or self.params["NAV_DLL_ACT"] > 0):
            texts.append(NO_GCS)
        return texts + [RESOLVE_FIRST] if texts else []
