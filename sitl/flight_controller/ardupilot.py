"""ArduPilot personality ``ardupilot-copter``: ArduCopter as this autopilot meets it.

What it does, each rule from the ArduPilot source (file and function in the modules named;
the committed readings: docs/firmware/ardupilot.md):

* AUTOPILOT_VERSION on MAV_CMD_REQUEST_MESSAGE: 4.5.7 official (:data:`COPTER_SW_VERSION`).
  [AP-ID-1]
* TIMESYNC: a request answered with the receive time (AP-TS-1), answers never answered
  (AP-TS-2); its own request on every link every 10 s, not a stream (AP-TS-3), ts1 in ns
  plus the system id (AP-TS-4).
* HEARTBEAT: MAV_AUTOPILOT_ARDUPILOTMEGA, type from FRAME_CLASS (ArduCopter/system.cpp
  ``get_frame_mav_type``), custom_mode the ArduCopter mode number, base_mode as
  ``GCS_MAVLINK_Copter::base_mode`` (:mod:`~sitl.flight_controller.ardupilot_modes`); boots in
  STABILIZE. [AP-HB-1, AP-HB-2]
* Streams: HEARTBEAT only until asked (every SRn_ rate defaults to 0, ArduCopter/GCS_Mavlink.cpp
  ``GCS_MAVLINK_Parameters::var_info``); stamped at send time (``AP_HAL::millis()`` in
  ``send_attitude`` / ``send_local_position``, docs/firmware/ardupilot.md AP-ST-1: latency
  shows in the values, not the stamps), the current estimate at every slot (AP-ST-2);
  SET_MESSAGE_INTERVAL faster than 0.8 x
  SCHED_LOOP_RATE denied with ArduPilot's text (GCS_Common.cpp ``set_message_interval``,
  ``cap_message_interval``); LOCAL_POSITION_NED only once the EKF has an origin
  (``send_local_position``; :mod:`~sitl.flight_controller.ardupilot_events`).
  [AP-SR-1, AP-SR-2, AP-SR-3]
* RC_CHANNELS_OVERRIDE only from SYSID_MYGCS, ArduPilot's value semantics and RC_OVERRIDE_TIME
  (:mod:`~sitl.flight_controller.rc_input`); SET_MODE / DO_SET_MODE, arming checks with
  ArduCopter's texts and MAV_RESULT_FAILED (:mod:`~sitl.flight_controller.ardupilot_arming`).
  [AP-RC-1, AP-ARM-1, AP-MD-3]
* Outputs: SERVOn_FUNCTION per output: RCIN passthrough armed or not, Script outputs from
  :meth:`set_output_pwm_chan_timeout`, MotorN from ArduCopter's idle mixer
  (:mod:`~sitl.flight_controller.servos`). The plant follows the outputs its airframe maps.
  [AP-SV-1, AP-SV-2, AP-SV-7]
* Parameters under ArduPilot's names, types and defaults, C-cast on the wire
  (:mod:`~sitl.flight_controller.ardupilot_params`); ``--defaults FILE`` loads a parameter file.
  [AP-PRM-1, AP-PRM-2]
* Scripting: :attr:`script_host` (None until a Lua host, :class:`sitl.flight_controller.scripting.
  ScriptHost` with ``srv=self.servos``, is attached) gets every message's bytes with
  ``deliver(frame, chan)`` (GCS_Common.cpp ``raw_packetReceived`` hands every packet to
  scripting) and ``run_due(now_ms)`` at each event (``next_due_ms()`` when it has one); its
  ``motors_initialised`` lets FRAME_CLASS 15 arm and its ``arming_failure`` blocks arming.
  [AP-SCR-3, AP-SCR-5, AP-ARM-6]

Lockstep: an RC_CHANNELS_OVERRIDE (any of the four actuator messages) from the companion ticks
the clock as on the core, whatever ArduCopter makes of it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from autopilot.vehicle.airframe import Airframe
from autopilot.wire.endpoint import MavLink, mavlink
from sitl.flight_controller.ardupilot_arming import THROTTLE_ZERO_PWM, CopterCommander
from sitl.flight_controller.ardupilot_events import CopterEvents
from sitl.flight_controller.ardupilot_modes import BOOT_MODE, MODES, CopterMode, ModeSwitch
from sitl.flight_controller.ardupilot_params import COPTER_PARAMETERS, FRAME_MAV_TYPE, FRAME_MOTORS
from sitl.flight_controller.commands import command_params
from sitl.flight_controller.core import FlightController
from sitl.flight_controller.failsafe_config import FailsafeConfig
from sitl.flight_controller.identity import addressed_to_us
from sitl.flight_controller.intake import ACTUATOR_MESSAGES
from sitl.flight_controller.lockstep import Answer
from sitl.flight_controller.params import Parameter, ParameterTable
from sitl.flight_controller.rc_input import RcInputs
from sitl.flight_controller.servos import NUM_SERVO_CHANNELS, ServoOutputs, servo_controls
from sitl.flight_controller.streams import Peer
from sitl.flight_controller.telemetry import ATTITUDE, LOCAL_POSITION_NED, Telemetry
from sitl.plant import Plant

M = mavlink
# streams a link can be asked for, all off by default (SRn_* = 0) but HEARTBEAT at 1 Hz
# (GCS_Common.cpp initialise_message_intervals_from_streamrates)
# AP-TS-3: ArduPilot's own TIMESYNC request when more than interval_ms = 10000 ms passed since
# the last (GCS_MAVLINK::update_receive, checked every millisecond here): at 10.001 s, 20.002 s...
TIMESYNC_REQUEST_MS = 10001.0
ARDUPILOT_RATES_HZ = {M.MAVLINK_MSG_ID_HEARTBEAT: 1.0, M.MAVLINK_MSG_ID_SYS_STATUS: 0.0,
                      ATTITUDE: 0.0, LOCAL_POSITION_NED: 0.0,
                      M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 0.0,
                      M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 0.0, M.MAVLINK_MSG_ID_RC_CHANNELS: 0.0,
                      M.MAVLINK_MSG_ID_TIMESYNC: 1000.0 / TIMESYNC_REQUEST_MS}
# AUTOPILOT_VERSION.flight_sw_version: ArduCopter 4.5.7, the release whose rules this reads,
# official (FIRMWARE_VERSION_TYPE_OFFICIAL 255), packed as GCS_Common.cpp
# ``GCS_MAVLINK::send_autopilot_version`` packs AP_FWVersion: major << 24 | minor << 16 |
# patch << 8 | fw_type. ``handle_command_request_message`` queues it with ``send_message``, so
# it follows the COMMAND_ACK, as the core sends it.
COPTER_SW_VERSION = 0x040507FF
CAP_MS_PER_LOOP_US = 1 / 800  # cap_message_interval: interval_ms*800 < loop_period_us


class CopterTelemetry(Telemetry):
    """The core's messages, with ArduPilot's SERVO_OUTPUT_RAW (the 16 outputs) and
    RC_CHANNELS (``radio_in``, GCS_Common.cpp ``send_rc_channels``)."""

    fc: ArduCopter

    def message(self, msg_id: int) -> Any:
        fc = self.fc
        now = self.clock.time_boot_ms
        if msg_id == M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW:
            return M.MAVLink_servo_output_raw_message(self.clock.time_usec & 0xFFFFFFFF, 0,
                                                      *fc.servos.all_pwm(now))
        if msg_id == M.MAVLINK_MSG_ID_RC_CHANNELS:
            count = 16 if fc.rc.has_had_rc_receiver else 0
            return M.MAVLink_rc_channels_message(now, count, *fc.rc.radio_in, 0, 0, 255)
        return super().message(msg_id)


class ArduCopter(FlightController):
    """ArduCopter around the plant (see the module docstring)."""

    name = "ardupilot-copter"
    mav_type = M.MAV_TYPE_QUADROTOR
    mav_autopilot = M.MAV_AUTOPILOT_ARDUPILOTMEGA
    param_encoding = "c_cast"
    companion_rates_hz = ARDUPILOT_RATES_HZ
    gcs_rates_hz = ARDUPILOT_RATES_HZ
    # AP-TS-3: the first request after 10 s of boot, on every (non-private) link; a timer
    stream_phases_ms = {M.MAVLINK_MSG_ID_TIMESYNC: TIMESYNC_REQUEST_MS}
    timer_ids = frozenset({M.MAVLINK_MSG_ID_TIMESYNC})
    commander_type = CopterCommander
    commander: CopterCommander

    def __init__(self, plant: Plant, airframe: Airframe, companion: MavLink,
                 gcs: Sequence[MavLink] = (), *, lockstep: bool = True,
                 failsafe: FailsafeConfig | None = None) -> None:
        super().__init__(plant, airframe, companion, gcs, lockstep=lockstep, failsafe=failsafe)
        self.airframe = airframe
        self.script_host: Any = None  # the Lua host (.scripting), when attached
        self.rc = RcInputs(self.param)
        self.servos = ServoOutputs(self.param, lambda chan: self.rc.radio_in[chan],
                                   self.frame_motors)
        self.events = CopterEvents(self)
        self.mode_switch = ModeSwitch()
        self.failsafe = self.events  # type: ignore[assignment]  # the core's event slot
        self.status.mode = BOOT_MODE  # type: ignore[assignment]  # CopterMode
        self.commander.bind(self)
        telemetry = CopterTelemetry(plant, airframe, self.clock, self.status, self.outputs,
                                    self.counters)
        telemetry.fc = self
        telemetry.flight_sw_version = COPTER_SW_VERSION
        telemetry.sample_stamps = False  # AP-ST-1, AP-ST-2
        # AP-TS-4: timesync_timestamp_ns() adds the system id to tell its own requests' answers
        telemetry.timesync_cookie_ns = int(self.param("SYSID_THISMAV"))
        self.params.on_change("SYSID_THISMAV",
                              lambda v: setattr(telemetry, "timesync_cookie_ns", int(v)))
        self.publisher.telemetry = telemetry
        self.params.on_change("FRAME_CLASS", lambda _v: self._frame_changed())
        for name in self.params.names():
            if name.startswith("SERVO") or name == "SCHED_LOOP_RATE":
                self.params.on_change(name, lambda _v: self.servos.reconfigure())
        self._frame_changed()
        self.update_outputs()

    # -- seams -----------------------------------------------------------------------------

    def parameters(self) -> ParameterTable:
        """ArduCopter's parameters (:mod:`sitl.flight_controller.ardupilot_params`)."""
        return ParameterTable([Parameter(name, value, ptype)
                               for name, value, ptype in COPTER_PARAMETERS], self.param_encoding)

    def param(self, name: str) -> float:
        """The live value of parameter ``name``."""
        return self.params[name]

    def interval_result(self, msg_id: float, interval_us: float) -> int | None:
        """DENIED, with ArduPilot's text, for an interval the scheduler cannot keep."""
        if not (math.isfinite(interval_us) and interval_us > 0):
            return None
        interval_ms = 1 if interval_us < 1000 else min(60000, int(interval_us) // 1000)
        loop_us = 1e6 / max(1.0, self.param("SCHED_LOOP_RATE"))
        capped = int(loop_us * CAP_MS_PER_LOOP_US) if interval_ms * 800 < loop_us else interval_ms
        if capped > interval_ms:
            mid = int(msg_id) if math.isfinite(msg_id) else 0
            self.reporter.statustext(M.MAV_SEVERITY_INFO, f"Requested rate for message ID "
                                     f"{mid} too fast. Increase SCHED_LOOP_RATE")
            return M.MAV_RESULT_DENIED
        return None

    def stream_available(self, msg_id: int) -> bool:
        """LOCAL_POSITION_NED only with an EKF origin (``send_local_position``)."""
        return msg_id != LOCAL_POSITION_NED or self.origin_set()

    # -- state the checks read -------------------------------------------------------------

    def origin_set(self) -> bool:
        """True once the EKF has an origin."""
        return self.events.origin_set()

    def frame_motors(self) -> int:
        """Motors of FRAME_CLASS (0 for a frame not modelled or undefined)."""
        return FRAME_MOTORS.get(int(self.param("FRAME_CLASS")), 0)

    def throttle_zero(self) -> bool:
        """ap.throttle_zero: no throttle on RC3 (control_in 0)."""
        return self.rc.radio_in[2] <= THROTTLE_ZERO_PWM

    def land_complete(self) -> bool:
        """ap.land_complete as ArduCopter's land detector sees it: motors at their lower limit
        because nobody gives it throttle (the passthrough outputs are not its motors)."""
        return self.throttle_zero()

    def _frame_changed(self) -> None:
        self.status.mav_type = FRAME_MAV_TYPE.get(int(self.param("FRAME_CLASS")),
                                                  M.MAV_TYPE_QUADROTOR)

    # -- the servo API the Lua host uses ----------------------------------------------------

    def set_output_pwm_chan_timeout(self, chan: int, pwm: int, timeout_ms: int) -> None:
        """SRV_Channels:set_output_pwm_chan_timeout(chan 0-based, pwm [us], timeout [ms]).

        The Lua host (``sitl.flight_controller.scripting.ScriptHost``) gets
        ``srv=self.servos``, whose free and Script outputs are a
        :class:`~sitl.flight_controller.srv_channels.SrvChannels`."""
        self.servos.set_output_pwm_chan_timeout(chan, pwm, timeout_ms, self.clock.time_boot_ms)
        self.update_outputs()

    def find_channel(self, function: int) -> int | None:
        """SRV_Channels:find_channel(function): the first 0-based output, or None."""
        return self.servos.find_channel(function)

    def attach_script(self, path: Path) -> None:
        """Load a Lua script as ArduPilot does at boot with SCR_ENABLE = 1 (AP_Scripting.cpp
        ``init``: the scripts of APM/scripts/), in
        :class:`sitl.flight_controller.scripting.ScriptHost` with ArduPilot's bindings over this
        flight controller.

        Raises
        ------
        ValueError
            SCR_ENABLE is not 1: ArduPilot would not run the script.
        """
        from sitl.flight_controller.scripting import ScriptHost

        if self.param("SCR_ENABLE") != 1:
            raise ValueError(f"{path}: SCR_ENABLE is {self.param('SCR_ENABLE'):g}, so "
                             "ArduPilot runs no script: set SCR_ENABLE 1")
        self.script_host = ScriptHost(
            path, millis=lambda: self.clock.time_boot_ms, armed=lambda: self.status.armed,
            srv=self.servos, get_param=lambda n: self.params[n] if n in self.params else None,
            send_text=self.reporter.statustext,
            send_mavlink=lambda chan, frame: self.peers[chan].link.send_frame(frame)
            if 0 <= chan < len(self.peers) else None,
            system_id=int(self.param("SYSID_THISMAV")), component_id=1,
            gcs_links=len(self.peers), heap_bytes=int(self.param("SCR_HEAP_SIZE")),
            vm_steps=int(self.param("SCR_VM_I_COUNT")))

    # -- outputs ---------------------------------------------------------------------------

    def read_mode_switch(self) -> None:
        """Copter::read_mode_switch on FLTMODE_CH, with valid RC input (:class:`ModeSwitch`)."""
        now = self.clock.time_boot_ms
        chan = int(self.param("FLTMODE_CH")) - 1
        valid = self.rc.has_had_rc_receiver or any(self.rc.has_override(c, now)
                                                   for c in range(len(self.rc.radio_in)))
        if not (0 <= chan < len(self.rc.radio_in) and valid):
            return
        position = self.mode_switch.update(self.rc.radio_in[chan], now)
        if position is not None:
            number = int(self.param(f"FLTMODE{position + 1}"))
            if number in MODES:
                self.commander.change_mode(CopterMode(number))

    def update_outputs(self) -> None:
        """The plant follows the outputs the airframe maps, as the servo stage drives them."""
        self.servos.armed = self.status.armed
        pwm = self.servos.all_pwm(self.clock.time_boot_ms)
        self.outputs.apply(servo_controls(pwm[:NUM_SERVO_CHANNELS], self.airframe))

    def on_arming_change(self) -> None:
        """Arm or disarm: Motor outputs change, the auto-disarm timer starts."""
        if self.status.armed:
            self.events.armed(self.clock.time_boot_ms)
        self.update_outputs()

    # -- incoming --------------------------------------------------------------------------

    def handle(self, msg: Any, peer: Peer) -> None:
        """Handle one message received on ``peer``, ArduPilot's way."""
        if self.script_host is not None:  # the bytes as received, on this link's channel
            self.script_host.deliver(msg.get_msgbuf(), self.peers.index(peer))
        mtype = msg.get_type()
        now = self.clock.time_boot_ms
        if mtype in ACTUATOR_MESSAGES:
            self._actuator_message(msg, peer)
        elif mtype == "TIMESYNC":  # AP-TS-1, AP-TS-2
            self.commands.timesync(msg, peer)
        elif mtype in ("COMMAND_LONG", "COMMAND_INT"):
            self.commands.command(msg, peer, command_params(msg))  # DO_SET_ACTUATOR: UNSUPPORTED
        elif mtype == "HEARTBEAT":
            if self.rc.from_gcs(msg.get_srcSystem()):
                self.rc.gcs_seen_ms = now  # GCS_MAVLINK::handle_heartbeat
        elif mtype == "SET_MODE":
            if msg.target_system in (0, self.param("SYSID_THISMAV")):
                self.commander.set_mode(float(msg.base_mode), float(msg.custom_mode), 0.0)
        else:
            self.commands.request(msg, peer)
            if mtype == "PARAM_SET":
                self.update_outputs()

    def _actuator_message(self, msg: Any, peer: Peer) -> None:
        if msg.get_type() != "HIL_ACTUATOR_CONTROLS" and not addressed_to_us(msg):
            self.counters.rejected["target"] += 1
            return
        stamp = getattr(msg, "time_usec", 0)
        answer = self.lockstep.answer(stamp, peer.link.reads) if peer.companion else Answer.NONE
        if msg.get_type() == "RC_CHANNELS_OVERRIDE":
            self.rc.handle_override(msg, self.clock.time_boot_ms)
            self.read_mode_switch()
            self.update_outputs()
        # SET_ACTUATOR_CONTROL_TARGET and HIL_ACTUATOR_CONTROLS: ArduCopter has no handler
        if answer is Answer.TICK:
            self._tick()

    # -- parameter files -------------------------------------------------------------------

    def load_defaults(self, text: str, source: str = "defaults") -> None:
        """Set parameters from a parameter file's text (MAVProxy ``param save`` / Mission
        Planner ``.param`` lines ``NAME VALUE`` or ``NAME,VALUE``, ``#`` comments), as
        ArduPilot SITL's ``--defaults`` does.

        Raises
        ------
        ValueError
            A line that is not NAME VALUE, an unknown name or a value the parameter refuses.
        """
        for number, line in enumerate(text.splitlines(), 1):
            body = line.split("#", 1)[0].replace(",", " ").split()
            if not body:
                continue
            if len(body) != 2:
                raise ValueError(f"{source}:{number}: expected NAME VALUE, got {line.strip()!r}")
            name, raw = body
            try:
                value = float(raw)
            except ValueError:
                raise ValueError(f"{source}:{number}: {name}: not a number: {raw!r}") from None
            if name not in self.params:
                raise ValueError(f"{source}:{number}: unknown parameter {name}")
            if not self.params.set(name, value):
                raise ValueError(f"{source}:{number}: {name} refuses {raw}")
        self.update_outputs()
