"""PX4 personalities: ``px4-1.13`` (:class:`Px4v113`) and ``px4-1.14`` (:class:`Px4v114`).

Rules, each from the PX4/PX4-Autopilot source (file and function below; committed readings:
docs/firmware/px4.md):

* HEARTBEAT: MAV_AUTOPILOT_PX4, PX4's custom_mode (:mod:`~sitl.flight_controller.modes`). [PX4-HB-1]
* Streams: the companion link is a MAVLINK_MODE_ONBOARD instance (``mavlink_main.cpp``
  ``configure_streams_to_default``): ATTITUDE 100 Hz, LOCAL_POSITION_NED 30 Hz,
  ATTITUDE_QUATERNION 50 Hz until SET_MESSAGE_INTERVAL asks otherwise.
  ``streams/LOCAL_POSITION_NED.hpp`` sends only a valid estimate (``xy_valid && v_xy_valid``:
  always, here), stamped by its own topic (``lpos.timestamp``), ATTITUDE by
  ``vehicle_attitude``'s: the seams :attr:`Px4v113.stream_phases_ms` and
  :attr:`position_interval_min_us` carry PX4's skew and EKF rate. Those stamps are the
  estimator's sample times, and a sample goes out once (docs/firmware/px4.md PX4-ST-1,
  PX4-ST-2, PX4-ST-3, :mod:`~sitl.flight_controller.telemetry`,
  :mod:`~sitl.flight_controller.streams`).
  [PX4-SR-1, PX4-SR-2]
* TIMESYNC (docs/firmware/px4.md, both versions alike on the wire): requests answered with
  ``hrt_absolute_time()`` in ns (PX4-TS-1, the core's :meth:`~sitl.flight_controller.commands.
  CommandHandler.timesync`), answers never answered (PX4-TS-2); the onboard link streams
  PX4's own requests at 10 Hz (PX4-TS-3: ``TIMESYNC`` in the ONBOARD rates).
* The offboard signal (``offboard_control_mode``, :class:`~sitl.flight_controller.px4_outputs.
  OffboardSignal`) gates OFFBOARD and arming in it, and its loss after COM_OF_LOSS_T is the
  offboard-loss failsafe. SET_POSITION_TARGET_LOCAL_NED publishes it in both versions
  (``handle_message_set_position_target_local_ned``); v1.13's SET_ACTUATOR_CONTROL_TARGET
  too (``actuator = true``, PR #18581). [PX4-OB-1, PX4-OB-2, PX4-OB-3]
* Commands are ACKed as PX4 does, arming and mode refusals TEMPORARILY_REJECTED with PX4's
  texts (:mod:`~sitl.flight_controller.px4_commander`); parameters under PX4's names
  (:mod:`~sitl.flight_controller.px4_params`), their changes take effect at once.
  [PX4-ARM-1, PX4-ARM-2, PX4-ARM-3, PX4-PRM-3]
* RC_CHANNELS_OVERRIDE and HIL_ACTUATOR_CONTROLS drive no output on PX4 (RC input, HIL only):
  ignored. [PX4-ID-2]
* AUTOPILOT_VERSION (REQUEST_MESSAGE): ``flight_sw_version`` 1.13.3 / 1.14.0 official, sent
  before the request's COMMAND_ACK (``handle_request_message_command``). [PX4-ID-1]

Per version, how the six outputs follow the companion:

* v1.13: SET_ACTUATOR_CONTROL_TARGET group 0 in OFFBOARD (``actuator_controls_0`` through the
  vehicle's mixer). PX4's mixer clamps out-of-range values; the SITL rejects and counts them
  (:mod:`~sitl.flight_controller.intake`, as for every profile: its fuzz figures rely on it), and
  NaN too. DO_SET_ACTUATOR is ACKed and drives AUX1-3 of control group 3
  (v1.13 ``handle_message_command_both``), none of the six. Offboard loss: COM_OBL_ACT.
  [PX4-OB-3, PX4-OB-4, PX4-FS-1]
* v1.14: SET_ACTUATOR_CONTROL_TARGET is gone (PR #20837); DO_SET_ACTUATOR is ACKed ACCEPTED
  (``Commander::handle_command``) and latched onto the outputs whose PWM_MAIN_FUNCn is an
  actuator set, in any mode while armed or prearmed (:class:`~sitl.flight_controller.px4_outputs.
  ActuatorSetOutputs`). COMMAND_INT carries x/y as params 5/6 divided by 1e7
  (``handle_message_command_int``). Offboard loss: COM_OBL_RC_ACT; only Disarm/Terminate
  change the outputs. [PX4-OB-5, PX4-OB-6, PX4-FS-2]
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from autopilot.vehicle.airframe import Airframe
from autopilot.wire.endpoint import MavLink, mavlink
from sitl.flight_controller.commands import CommandHandler, command_params
from sitl.flight_controller.core import FlightController
from sitl.flight_controller.failsafe_config import FailsafeConfig
from sitl.flight_controller.identity import COMPONENT_ID, SYSTEM_ID, addressed_to_us
from sitl.flight_controller.lockstep import Answer
from sitl.flight_controller.params import ParameterTable
from sitl.flight_controller.px4_commander import Px4Commander, Px4v113Commander, Px4v114Commander
from sitl.flight_controller.px4_outputs import (
    ActuatorSetOutputs,
    OffboardSignal,
    Px4v113Failsafe,
    Px4v114Failsafe,
    setpoint_keepalive,
)
from sitl.flight_controller.px4_params import table, v113_params, v114_params
from sitl.flight_controller.streams import COMPANION_RATES_HZ, Peer
from sitl.plant import Plant

M = mavlink
PREARM_ALWAYS = 2  # COM_PREARM_MODE "Always" (commander_params.c); 1 needs a safety switch
# MAVLINK_MODE_ONBOARD defaults (mavlink_main.cpp configure_streams_to_default)
ONBOARD_RATES_HZ = {**COMPANION_RATES_HZ, M.MAVLINK_MSG_ID_ATTITUDE: 100.0,
                    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 30.0,
                    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 50.0}
# how far LOCAL_POSITION_NED's stamp lies from ATTITUDE's on PX4 (two topics, two publishers),
# and the EKF2 filter period that bounds its rate (EKF2_PREDICT_US = 10000 us, ekf2_params.c):
# 0 for now: switched on after merging wt-auto's pairing, pitch_hover_30 flies (0.53 cm,
# 0.13 deg on both versions) but the *_disturbed missions miss the tilt-rate RMS share
# (pitch_hover_30_disturbed 0.2548 > 0.25) and tests/autopilot/logs/test_logs.py counts
# unskewed pairs
PX4_POSITION_PHASE_MS = 3.0
PX4_POSITION_INTERVAL_MIN_US = 10000.0


def px4_command_params(msg: Any) -> list[float]:
    """The params PX4 puts into ``vehicle_command``: COMMAND_INT x, y divided by 1e7."""
    p = command_params(msg)
    if msg.get_type() == "COMMAND_INT":
        p[4], p[5] = msg.x / 1e7, msg.y / 1e7
    return p


class Px4(FlightController):
    """What both PX4 versions share (see the module docstring)."""

    mav_autopilot = M.MAV_AUTOPILOT_PX4
    companion_rates_hz = ONBOARD_RATES_HZ
    stream_phases_ms = {M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: PX4_POSITION_PHASE_MS}
    position_interval_min_us = PX4_POSITION_INTERVAL_MIN_US
    stream_type = OffboardSignal
    # AUTOPILOT_VERSION.flight_sw_version: major << 24 | minor << 16 | patch << 8 | type
    # (255 = FIRMWARE_VERSION_TYPE_OFFICIAL), as px4_firmware_version() packs it
    flight_sw_version = 0
    commander: Px4Commander
    stream: OffboardSignal
    failsafe: Px4v113Failsafe | Px4v114Failsafe

    def __init__(self, plant: Plant, airframe: Airframe, companion: MavLink,
                 gcs: Sequence[MavLink] = (), *, lockstep: bool = True,
                 failsafe: FailsafeConfig | None = None) -> None:
        self.airframe = airframe
        super().__init__(plant, airframe, companion, gcs, lockstep=lockstep, failsafe=failsafe)
        telemetry = self.publisher.telemetry
        telemetry.flight_sw_version = self.flight_sw_version
        telemetry.capabilities |= M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        # REQUEST_MESSAGE: the message before its COMMAND_ACK (mavlink_receiver.cpp,
        # ``handle_request_message_command`` sends through the stream at once; ``acknowledge``
        # publishes vehicle_command_ack, which the link sends later; stored v1.13-era source)
        self.commands.message_before_ack = True
        params = self.params
        self.commander.params = params
        self.failsafe.params = params
        self._loss_timeout(params["COM_OF_LOSS_T"])
        params.on_change("COM_OF_LOSS_T", self._loss_timeout)
        self.commander.gcs.loss_s = params["COM_DL_LOSS_T"]
        params.on_change("COM_DL_LOSS_T", lambda v: setattr(self.commander.gcs, "loss_s", v))

    def _loss_timeout(self, seconds: float) -> None:
        self.stream.timeout_steps = self.clock.steps(seconds)

    def version_params(self) -> ParameterTable:
        """The version's parameter table."""
        raise NotImplementedError

    def parameters(self) -> ParameterTable:
        return self.version_params()

    def handle(self, msg: Any, peer: Peer) -> None:
        """PX4's handling of one message (module docstring); the rest as the core does."""
        mtype = msg.get_type()
        if mtype == "HEARTBEAT":
            self.commander.gcs.heartbeat(msg)
        elif mtype == "SET_POSITION_TARGET_LOCAL_NED":
            if addressed_to_us(msg):
                self._position_target(msg)
        elif mtype in ("HIL_ACTUATOR_CONTROLS", "RC_CHANNELS_OVERRIDE"):
            self.ignored_answer(peer, getattr(msg, "time_usec", 0))
        elif mtype in ("COMMAND_LONG", "COMMAND_INT") and msg.command == \
                M.MAV_CMD_DO_SET_ACTUATOR:
            self._do_set_actuator(msg, peer)
        else:
            if mtype == "COMMAND_LONG" and msg.command == M.MAV_CMD_SET_MESSAGE_INTERVAL and \
                    msg.param1 == M.MAVLINK_MSG_ID_LOCAL_POSITION_NED and msg.param2 > 0:
                msg.param2 = max(msg.param2, self.position_interval_min_us)  # EKF rate
            super().handle(msg, peer)

    def _position_target(self, msg: Any) -> None:
        refusal = setpoint_keepalive(msg)
        if refusal is not None:
            self.commander.text(refusal)  # mavlink_log_critical
        else:
            self.keepalive()

    def keepalive(self) -> None:
        """An ``offboard_control_mode`` was published: the signal is fresh again."""
        self.stream.keepalive(self.clock.step)
        if self.status.failsafe_active:
            self.failsafe.regained()

    def _do_set_actuator(self, msg: Any, peer: Peer) -> None:
        """``handle_message_command_both``: a command for another system or component is
        ACKed FAILED (``evaluate_target_ok``); ours is ACKed and applied by the version."""
        if msg.target_system != SYSTEM_ID or msg.target_component not in (0, COMPONENT_ID):
            CommandHandler.ack(peer, msg, M.MAV_RESULT_FAILED)
            return
        # queued: it leaves with the state the tick publishes (one datagram per control
        # period, as PX4's MAVLink thread sends), or at once when nothing was published
        peer.link.queue(M.MAVLink_command_ack_message(msg.command, M.MAV_RESULT_ACCEPTED, 0, 0,
                                                      msg.get_srcSystem(),
                                                      msg.get_srcComponent()))
        if self.actuator_set(px4_command_params(msg)):
            self.counters.obeyed += 1
            self.answered(peer, 0)
        else:
            self.ignored_answer(peer, 0)
        peer.link.flush()

    def answered(self, peer: Peer, stamp: int) -> None:
        """The companion answered the published state (``stamp`` us, 0: unstamped): tick the
        lockstep clock. The handshake is the SITL's, not PX4's: a command PX4 ignores still
        answers, so the flight goes on as it would on PX4 in real time."""
        if peer.companion and self.lockstep.answer(stamp, peer.link.reads) is Answer.TICK:
            self._tick()

    def ignored_answer(self, peer: Peer, stamp: int) -> None:
        """An actuator message PX4 takes no output from: counted, and an answer."""
        self.counters.ignored += 1
        self.answered(peer, stamp)

    def actuator_set(self, params: list[float]) -> bool:
        """Apply a DO_SET_ACTUATOR of ours; True when it drove the outputs."""
        return False


class Px4v113(Px4):
    """PX4 v1.13 (legacy mixer, actuator_controls groups)."""

    name = "px4-1.13"
    flight_sw_version = 0x010D03FF  # v1.13.3
    commander_type = Px4v113Commander
    failsafe_type = Px4v113Failsafe

    def version_params(self) -> ParameterTable:
        return table(v113_params(self.config, SYSTEM_ID))

    def handle(self, msg: Any, peer: Peer) -> None:
        if msg.get_type() == "SET_ACTUATOR_CONTROL_TARGET" and addressed_to_us(msg):
            self.keepalive()  # offboard_control_mode.actuator = true, every message
        super().handle(msg, peer)

    def actuator_set(self, params: list[float]) -> bool:
        return False  # AUX1-3 of control group 3: none of the six outputs


class Px4v114(Px4):
    """PX4 v1.14 (control allocation, output functions, HealthAndArmingChecks)."""

    name = "px4-1.14"
    flight_sw_version = 0x010E00FF  # v1.14.0
    commander_type = Px4v114Commander
    failsafe_type = Px4v114Failsafe
    failsafe: Px4v114Failsafe

    def __init__(self, plant: Plant, airframe: Airframe, companion: MavLink,
                 gcs: Sequence[MavLink] = (), *, lockstep: bool = True,
                 failsafe: FailsafeConfig | None = None) -> None:
        super().__init__(plant, airframe, companion, gcs, lockstep=lockstep, failsafe=failsafe)
        self.outputs_set = ActuatorSetOutputs(airframe, self.params)
        self.commander.after_change = self.failsafe.after_change = self.refresh_outputs
        for name in self.params.names():
            if name.startswith("PWM_MAIN_FUNC") or name == "COM_PREARM_MODE":
                self.params.on_change(name, lambda _v: self.refresh_outputs())
        self.refresh_outputs()

    def version_params(self) -> ParameterTable:
        return table(v114_params(self.config, SYSTEM_ID, self.airframe))

    def handle(self, msg: Any, peer: Peer) -> None:
        if msg.get_type() == "SET_ACTUATOR_CONTROL_TARGET":
            self.ignored_answer(peer, msg.time_usec)  # removed in v1.14: no offboard signal
            return
        super().handle(msg, peer)

    @property
    def prearmed(self) -> bool:
        """``getPrearmState``: COM_PREARM_MODE Always (the SITL has no safety switch)."""
        return int(self.params["COM_PREARM_MODE"]) == PREARM_ALWAYS

    def actuator_set(self, params: list[float]) -> bool:
        if not self.outputs_set.set(params):
            return False
        self.refresh_outputs()
        return self.status.armed or self.prearmed

    def refresh_outputs(self) -> None:
        """The outputs from the latched values, the output functions and the arming state."""
        self.outputs.apply(self.outputs_set.controls(self.status.armed or self.prearmed))
