"""The ArduCopter parameters the personality holds, under ArduPilot's names, types and defaults.

Each default is the firmware's (file in the comment); the MAV_PARAM_TYPE is the AP_Param type
of the variable (AP_Int8 -> INT8, AP_Int16 -> INT16, AP_Int32 -> INT32, AP_Float -> REAL32),
which ArduPilot sends C-cast in PARAM_VALUE.param_value (GCS_Param.cpp; capabilities()
announces MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT) [AP-PRM-1, AP-PRM-2]. SERVOn_* come from
:func:`sitl.flight_controller.servos.servo_parameters`.
"""

from __future__ import annotations

from autopilot.wire.endpoint import mavlink
from sitl.flight_controller.servos import servo_parameters

M = mavlink
INT8, INT16, INT32, REAL32 = (M.MAV_PARAM_TYPE_INT8, M.MAV_PARAM_TYPE_INT16,
                              M.MAV_PARAM_TYPE_INT32, M.MAV_PARAM_TYPE_REAL32)

# (name, default, MAV_PARAM_TYPE)
COPTER_PARAMETERS: list[tuple[str, float, int]] = [
    ("SYSID_THISMAV", 1.0, INT16),  # ArduCopter/Parameters.cpp, MAV_SYSTEM_ID
    ("SYSID_MYGCS", 255.0, INT16),  # ArduCopter/Parameters.cpp GSCALAR(sysid_my_gcs, 255)
    ("FS_GCS_ENABLE", 0.0, INT8),  # Parameters.cpp FS_GCS_DISABLED
    ("FS_GCS_TIMEOUT", 5.0, REAL32),  # Parameters.cpp (4.5), s; older firmware: fixed 5 s
    ("FS_THR_ENABLE", 1.0, INT8),  # Parameters.cpp FS_THR_ENABLED_ALWAYS_RTL
    ("FS_THR_VALUE", 975.0, INT16),  # Parameters.cpp FS_THR_VALUE_DEFAULT, us
    ("DISARM_DELAY", 10.0, INT8),  # Parameters.cpp AUTO_DISARMING_DELAY, s
    ("FLTMODE_CH", 5.0, INT8),  # Parameters.cpp CH_MODE_DEFAULT
    *((f"FLTMODE{n}", 0.0, INT8) for n in range(1, 7)),  # Parameters.cpp FLIGHT_MODE_n: STABILIZE
    ("INITIAL_MODE", 0.0, INT8),  # Parameters.cpp: STABILIZE
    ("FRAME_CLASS", 0.0, INT8),  # Parameters.cpp: 0 undefined on hardware (SITL builds: 1)
    ("FRAME_TYPE", 1.0, INT8),  # Parameters.cpp: X
    ("ANGLE_MAX", 3000.0, INT16),  # Parameters.cpp DEFAULT_ANGLE_MAX, cdeg
    ("ARMING_CHECK", 1.0, INT32),  # libraries/AP_Arming/AP_Arming.cpp CHECK: ARMING_CHECK_ALL
    ("SCHED_LOOP_RATE", 400.0, INT16),  # libraries/AP_Scheduler: Copter's 400 Hz main loop
    ("SCR_ENABLE", 0.0, INT8),  # libraries/AP_Scripting/AP_Scripting.cpp ENABLE
    ("SCR_HEAP_SIZE", 204800.0, INT32),  # AP_Scripting.cpp SCRIPTING_HEAP_SIZE (F7/H7 boards)
    ("SCR_VM_I_COUNT", 10000.0, INT32),  # AP_Scripting.cpp VM_I_COUNT: instructions per run
    ("RC_OVERRIDE_TIME", 3.0, REAL32),  # libraries/RC_Channel/RC_Channels_VarInfo.h, s
    ("RC_OPTIONS", 32.0, INT32),  # RC_Channels_VarInfo.h: ARMING_CHECK_THROTTLE (bit 5)
    ("MOT_SPIN_ARM", 0.10, REAL32),  # libraries/AP_Motors/AP_MotorsMulticopter.cpp
    *((name, value, INT8 if name.endswith("_REVERSED") else INT16)
      for name, value in servo_parameters()),  # libraries/SRV_Channel/SRV_Channel.cpp
]

# FRAME_CLASS -> motors of the frame (AP_MotorsMatrix::setup_*_matrix; TRI: 3 motors and the
# tail servo on Motor7, AP_MotorsTri). Others are not modelled: "Check frame class and type".
FRAME_MOTORS = {1: 4, 2: 6, 3: 8, 4: 8, 5: 6, 7: 3, 15: 0}
# FRAME_CLASS 15 (Scripting Matrix): the script adds the motors (none, for dualduct.lua) and
# its MotorsMatrix:init() initialises them (AP_MotorsMatrix::init): until then the frame
# counts as not initialised ("Check frame class and type"; AP-ARM-6)
FRAME_SCRIPTING_MATRIX = 15

# FRAME_CLASS -> HEARTBEAT.type (ArduCopter/system.cpp Copter::get_frame_mav_type)
FRAME_MAV_TYPE = {0: M.MAV_TYPE_QUADROTOR, 1: M.MAV_TYPE_QUADROTOR, 2: M.MAV_TYPE_HEXAROTOR,
                  3: M.MAV_TYPE_OCTOROTOR, 4: M.MAV_TYPE_OCTOROTOR, 5: M.MAV_TYPE_HEXAROTOR,
                  6: M.MAV_TYPE_HELICOPTER, 7: M.MAV_TYPE_TRICOPTER}
