"""The messages the flight controller publishes, built from the plant and its own status.

``time_boot_ms`` of the state (ATTITUDE, ATTITUDE_QUATERNION, LOCAL_POSITION_NED) is the time
of its sample, as PX4 stamps its estimator topics (docs/firmware/px4.md PX4-ST-1, PX4-ST-2): the
sensor model (:mod:`sitl.sensors`) keeps the truth sample's time and delays samples by
``latency_s``, so the stamp lies that much behind the publication (to the grid of the physics
steps at which the state is measured). ArduPilot stamps them when sending (AP-ST-1):
:attr:`Telemetry.sample_stamps` False. Every other stamp is simulation time at publication
(SERVO_OUTPUT_RAW, ACTUATOR_OUTPUT_STATUS, the flight controller's own TIMESYNC requests).
The state is measured once per physics step, so every state message of one step shares one
noise draw.
SERVO_OUTPUT_RAW carries the PWM of the applied command by the airframe's output mapping (thrust
cut: pwm_min on the thrust channels, tilts at trim). ACTUATOR_OUTPUT_STATUS: ``actuator[0..5]``
the applied normalised controls [T1, T2, alpha1, alpha2, beta1, beta2], ``actuator[6..11]`` the
plant's actual actuator states [N, N, rad, rad, rad, rad] (the servo feedback reports compare
with the command), marked by ``active`` :data:`~autopilot.wire.protocol.SERVO_FEEDBACK_ACTIVE`.
SYS_STATUS reports the rejected
actuator commands as communication errors and, during a failsafe, unhealthy motor outputs.
"""

from __future__ import annotations

from typing import Any

from autopilot.frames import euler_to_quaternion
from autopilot.vehicle.actuators import controls_to_pwm
from autopilot.vehicle.airframe import Airframe
from autopilot.wire.endpoint import mavlink
from autopilot.wire.protocol import SERVO_FEEDBACK_ACTIVE
from sitl.clock import SimClock
from sitl.flight_controller.outputs import Outputs
from sitl.flight_controller.reporting import Counters
from sitl.flight_controller.status import VehicleStatus, heartbeat_message
from sitl.plant import Plant

M = mavlink
ATTITUDE = M.MAVLINK_MSG_ID_ATTITUDE
ATTITUDE_QUATERNION = M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION
LOCAL_POSITION_NED = M.MAVLINK_MSG_ID_LOCAL_POSITION_NED
STATE_IDS = frozenset({ATTITUDE, ATTITUDE_QUATERNION, LOCAL_POSITION_NED})

_SENSORS = (M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
            | M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
            | M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
            | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS)
_SERVO_CHANNELS = 16  # SERVO_OUTPUT_RAW servo1_raw..servo16_raw
_ACTUATOR_STATUS_SIZE = 32  # ACTUATOR_OUTPUT_STATUS.actuator
CORE_SW_VERSION = 0x00010000  # AUTOPILOT_VERSION.flight_sw_version of the core: 0.1.0 (dev)


def autopilot_version_message(capabilities: int, flight_sw_version: int) -> Any:
    """AUTOPILOT_VERSION with ``capabilities`` (MAV_PROTOCOL_CAPABILITY flags) and the packed
    ``flight_sw_version`` (:func:`autopilot.wire.protocol.decode_flight_sw_version`), the rest 0."""
    return M.MAVLink_autopilot_version_message(capabilities, flight_sw_version, 0, 0, 0,
                                               [0] * 8, [0] * 8, [0] * 8, 0, 0, 0)


class Telemetry:
    """Builds each published message of the current simulation step.

    Parameters
    ----------
    plant : Plant
        Measured state and actual actuator states.
    airframe : Airframe
        Output mapping of SERVO_OUTPUT_RAW.
    clock : SimClock
        Simulation time of the stamps.
    status : VehicleStatus
        Arming, mode and failsafe for HEARTBEAT and SYS_STATUS.
    outputs : Outputs
        The applied command.
    counters : Counters
        Rejected commands for SYS_STATUS.
    """

    def __init__(self, plant: Plant, airframe: Airframe, clock: SimClock, status: VehicleStatus,
                 outputs: Outputs, counters: Counters) -> None:
        self.plant = plant
        self.airframe = airframe
        self.clock = clock
        self.status = status
        self.outputs = outputs
        self.counters = counters
        # AUTOPILOT_VERSION: MAV_PROTOCOL_CAPABILITY flags and the firmware version (a
        # personality sets its own: GCSs pick the parameter encoding from the flags)
        self.capabilities = M.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | \
            M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        self.flight_sw_version = CORE_SW_VERSION
        # state stamps are the sample's time and a sample goes out once (PX4-ST-1, PX4-ST-2,
        # PX4-ST-3); False: the publication's time at every slot (AP-ST-1, AP-ST-2)
        self.sample_stamps = True
        self.timesync_cookie_ns = 0  # added to the ts1 of the FC's own TIMESYNC requests
        self._state_step = -1  # step of the cached measurement
        self._state_msgs: dict[int, Any] = {}
        self._measured: Any = None
        self.sample_usec = 0  # us, simulation time of the current step's state sample

    def message(self, msg_id: int) -> Any:
        """The message ``msg_id`` (a MAVLINK_MSG_ID_*) of this step."""
        if msg_id in STATE_IDS:
            return self._state_message(msg_id)
        if msg_id == M.MAVLINK_MSG_ID_HEARTBEAT:
            return heartbeat_message(self.status)
        if msg_id == M.MAVLINK_MSG_ID_SYS_STATUS:
            return self._sys_status()
        if msg_id == M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW:
            pwm = controls_to_pwm(self.outputs.applied, self.airframe)
            raw = [int(pwm.get(ch, 0)) for ch in range(1, _SERVO_CHANNELS + 1)]
            return M.MAVLink_servo_output_raw_message(self.clock.time_usec & 0xFFFFFFFF, 0, *raw)
        if msg_id == M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS:
            # the actuators' own state [T1, T2, alpha1, alpha2, beta1, beta2], not a whole
            # PlantState copy (twelve arrays) for six numbers
            values = list(self.outputs.applied) + [float(v) for v in self.plant.actuators.state]
            values += [0.0] * (_ACTUATOR_STATUS_SIZE - len(values))
            return M.MAVLink_actuator_output_status_message(self.clock.time_usec,
                                                            SERVO_FEEDBACK_ACTIVE, values)
        if msg_id == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return autopilot_version_message(self.capabilities, self.flight_sw_version)
        if msg_id == M.MAVLINK_MSG_ID_TIMESYNC:  # PX4-TS-3, AP-TS-4: a request, boot time [ns]
            return M.MAVLink_timesync_message(0, self.clock.time_usec * 1000
                                              + self.timesync_cookie_ns)
        raise KeyError(msg_id)

    def _sys_status(self) -> Any:
        rejected = min(self.counters.rejected_total, 65535)
        health = _SENSORS | M.MAV_SYS_STATUS_GEOFENCE  # no fence: never in breach
        if self.status.failsafe_active:
            health &= ~M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
        return M.MAVLink_sys_status_message(_SENSORS, _SENSORS, health, 0,
                                            65535, -1, -1,  # no battery: voltage, current, %
                                            0, rejected, rejected, 0, 0, 0)

    def _state_message(self, msg_id: int) -> Any:
        if self._state_step != self.clock.step:
            self._measured = self.plant.measure()
            self._state_msgs = {}
            self._state_step = self.clock.step
            # the sample's age in whole microseconds: exact on the physics grid
            self.sample_usec = self.clock.time_usec - round((self.plant.t - self._measured.t)
                                                            * 1e6)
        msg = self._state_msgs.get(msg_id)
        if msg is None:
            m = self._measured
            ms = (self.sample_usec // 1000) & 0xFFFFFFFF if self.sample_stamps else \
                self.clock.time_boot_ms
            roll, pitch, yaw = m.attitude
            p, q, r = m.rates
            if msg_id == ATTITUDE:
                msg = M.MAVLink_attitude_message(ms, roll, pitch, yaw, p, q, r)
            elif msg_id == LOCAL_POSITION_NED:
                msg = M.MAVLink_local_position_ned_message(ms, *m.position, *m.velocity)
            else:
                qw, qx, qy, qz = euler_to_quaternion(roll, pitch, yaw)
                msg = M.MAVLink_attitude_quaternion_message(ms, qw, qx, qy, qz, p, q, r,
                                                            [0.0, 0.0, 0.0, 0.0])
            self._state_msgs[msg_id] = msg
        return msg
