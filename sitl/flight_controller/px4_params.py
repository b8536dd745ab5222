"""The PX4 parameters the personalities hold, under PX4's names, and what their values mean.

Each :class:`Px4Param` carries PX4's own default (``default``, from the commander_params.c /
mixer_module params of the version) and the value the SITL boots with (``setup``): the vehicle
comes up configured as README "Real flight controllers" tells a user to configure it, so
``dualduct sim`` flies; every value is readable and settable over the PARAM protocol
(PX4's bytewise integers, :mod:`sitl.flight_controller.params`), and setting PX4's default back
shows what an unconfigured PX4 does. The offboard-loss timeout and action boot from the SITL's
:class:`~sitl.flight_controller.failsafe_config.FailsafeConfig` (the mission's ``sim.failsafe``
block).

Sources (PX4/PX4-Autopilot files; [rule] ids: docs/firmware/px4.md):

* v1.13: src/modules/commander/commander_params.c before the v1.14 failsafe rework
  (COM_OBL_ACT still exists; COM_OF_LOSS_T 0.5 s, COM_PREARM_MODE 1, COM_RC_IN_MODE 0..2 in
  the stored version; v1.13 added COM_RC_IN_MODE 3/4, not needed on its OFFBOARD path); [PX4-PRM-1]
* v1.14: commander_params.c with COM_OBL_RC_ACT 7 "Disarm", COM_OF_LOSS_T 1.0 s,
  COM_PREARM_MODE 0; COM_RC_IN_MODE 4 "stick input disabled"
  (HealthAndArmingChecks/checks/rcAndDataLinkCheck.cpp); PWM_MAIN_FUNCn, default 0 Disabled,
  301..306 "Offboard Actuator Set 1..6" (src/lib/mixer_module/output_functions.yaml). [PX4-PRM-2]
* both: NAV_RCL_ACT default 2 Return (1 Hold, 2 Return, 3 Land, 5 Terminate, 6 Disarm/Lockdown),
  COM_RCL_EXCEPT default 0, bit 2 (value 4) Offboard; the setup sets COM_RCL_EXCEPT = 4, since
  without RC PX4 1.13 flies the RC-loss action instead of OFFBOARD. [PX4-RC-1, PX4-RC-4]
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from autopilot.vehicle.airframe import Airframe
from autopilot.wire.endpoint import mavlink
from sitl.flight_controller.failsafe_config import FailsafeConfig
from sitl.flight_controller.params import Parameter, ParameterTable

M = mavlink
INT32 = M.MAV_PARAM_TYPE_INT32
ACTUATOR_SET_1 = 301  # PWM_MAIN_FUNCn of "Peripheral via Actuator Set 1" (output_functions.yaml)
ACTUATOR_SETS = 6  # Offboard_Actuator_Set: start 301, count 6
MAIN_OUTPUTS = 8  # PWM_MAIN_FUNC1..8 (an FMU's MAIN outputs)
RC_DISABLED = 4  # COM_RC_IN_MODE "stick input disabled" (v1.14 rcAndDataLinkCheck.cpp)
RCL_EXCEPT_OFFBOARD = 1 << 2  # COM_RCL_EXCEPT bit 2 "Offboard" (RCLossExceptionBits)
NAV_RCL_ACT_RETURN = 2  # NAV_RCL_ACT's default (commander_params.c, v1.13 and v1.14)

# v1.13 COM_OBL_ACT (no RC): -1 Disabled, 0 Land, 1 Hold, 2 Return, 3 Terminate, 4 Lockdown.
# Return is flown as the land loop (the SITL has no home to return to); Terminate and Lockdown
# put the outputs to their disarmed values, as the disarm action does. None: no failsafe.
OBL_ACT_V113 = {-1: None, 0: "land", 1: "hold-trim", 2: "land", 3: "disarm", 4: "disarm"}
OBL_ACT_FROM_CONFIG_V113 = {"land": 0, "hold-trim": 1, "disarm": 4}
# v1.14 COM_OBL_RC_ACT (failsafe.cpp fromOffboardLossActParam): the navigation mode PX4
# switches to; 6 Terminate and 7 Disarm stop the outputs, the others leave the actuator-set
# outputs latched (PX4's own controllers drive no actuator-set function).
OBL_RC_ACT_V114 = {0: "Position", 1: "Altitude", 2: "Stabilized", 3: "Return", 4: "Land",
                   5: "Hold", 6: "Terminate", 7: "Disarm"}
OBL_RC_ACT_FROM_CONFIG_V114 = {"land": 4, "hold-trim": 5, "disarm": 7}


@dataclass(frozen=True)
class Px4Param:
    """One PX4 parameter: PX4's default and the SITL's boot value."""

    name: str
    default: float  # PX4's own default for this version
    setup: float | None = None  # boot value where the README's setup changes it
    integer: bool = True  # INT32 (bytewise on the wire), else REAL32
    minimum: float = -2**31
    maximum: float = 2**31 - 1

    def parameter(self) -> Parameter:
        """The table entry, holding the boot value."""
        value = self.default if self.setup is None else self.setup
        return Parameter(self.name, value, INT32 if self.integer else M.MAV_PARAM_TYPE_REAL32,
                         self.minimum, self.maximum)


def common_params(config: FailsafeConfig, system_id: int, rc_in_mode: Px4Param,
                  loss_default: float, prearm_default: int,
                  rcl_except_max: int) -> list[Px4Param]:
    """The parameters both versions hold (their defaults differ where noted)."""
    return [
        # the README's setup: RC loss ignored in OFFBOARD (the SITL has no RC) [PX4-RC-4]
        Px4Param("COM_RCL_EXCEPT", 0, RCL_EXCEPT_OFFBOARD, minimum=0, maximum=rcl_except_max),
        Px4Param("NAV_RCL_ACT", NAV_RCL_ACT_RETURN, minimum=1, maximum=6),
        Px4Param("MAV_SYS_ID", 1, system_id, minimum=1, maximum=250),  # reboot required
        Px4Param("COM_OF_LOSS_T", loss_default, config.offboard_loss_timeout_s, integer=False,
                 minimum=0.0, maximum=60.0),
        rc_in_mode,
        Px4Param("NAV_DLL_ACT", 0, minimum=0, maximum=6),  # 0 Disabled (commander_params.c)
        Px4Param("COM_DL_LOSS_T", 10, minimum=5, maximum=300),  # s, GCS connection loss
        Px4Param("COM_PREARM_MODE", prearm_default, 0, minimum=0, maximum=2),
    ]


def v113_params(config: FailsafeConfig, system_id: int) -> list[Px4Param]:
    """PX4 v1.13: offboard loss by COM_OBL_ACT (no RC, as in the SITL) or COM_OBL_RC_ACT."""
    return [*common_params(config, system_id,
                           Px4Param("COM_RC_IN_MODE", 0, minimum=0, maximum=2), 0.5, 1, 7),
            Px4Param("COM_OBL_ACT", 0, OBL_ACT_FROM_CONFIG_V113[config.action],
                     minimum=-1, maximum=4),
            Px4Param("COM_OBL_RC_ACT", 0, minimum=-1, maximum=7)]


def v114_params(config: FailsafeConfig, system_id: int, airframe: Airframe) -> list[Px4Param]:
    """PX4 v1.14: COM_OBL_RC_ACT for every offboard loss, output functions per MAIN output."""
    setup_funcs = output_function_setup(airframe)
    return [*common_params(config, system_id,
                           Px4Param("COM_RC_IN_MODE", 3, RC_DISABLED, minimum=0, maximum=4),
                           1.0, 0, 31),
            Px4Param("COM_OBL_RC_ACT", 0, OBL_RC_ACT_FROM_CONFIG_V114[config.action],
                     minimum=0, maximum=7),
            *(Px4Param(f"PWM_MAIN_FUNC{n}", 0, setup_funcs.get(n), minimum=0, maximum=2095)
              for n in range(1, MAIN_OUTPUTS + 1))]


def output_function_setup(airframe: Airframe) -> dict[int, int]:
    """{MAIN output: function}: the airframe's k-th output on "Actuator Set k" (301..306)."""
    return {ch.channel: ACTUATOR_SET_1 + k for k, ch in enumerate(airframe.outputs)
            if 1 <= ch.channel <= MAIN_OUTPUTS}


def table(params: Iterable[Px4Param]) -> ParameterTable:
    """The PARAM-protocol table of ``params`` (PX4's bytewise integers)."""
    return ParameterTable([p.parameter() for p in params], "bytewise")
