"""ArduPilot's servo output stage: SERVOn_FUNCTION decides what each of the 16 outputs carries.

Rules (ArduPilot source, file and function; [rule] ids: docs/firmware/ardupilot.md):

* RCIN passthrough: ``SRV_Channel::output_ch`` (libraries/SRV_Channel/SRV_Channel_aux.cpp)
  copies ``rc().channel(function - k_rcin1)->get_radio_in()`` to an output whose function is
  RCIN1..RCIN16 (51..66), and the input of the same number for k_manual (1). There is no
  arming check: the output follows its input armed or not. Only an output whose
  SERVOn_FUNCTION says so follows an input. [AP-SV-1]
* Every other output (Script1..16 = 94..109 and the rest):
  :class:`~sitl.flight_controller.srv_channels.SrvChannels`, the one model of
  ``SRV_Channels::set_output_pwm_chan_timeout`` (the PWM holds
  for ceil(timeout / loop period) main loops; after it a Script output keeps its last PWM
  unless the script gave its function a scaled output), ``set_output_scaled`` and
  ``calc_pwm`` (:meth:`ServoOutputs.main_loops`, once per main loop). [AP-SV-2, AP-SV-3]
* Motor1..8 (33..40): ArduCopter's own mixer (AP_MotorsMulticopter::output_to_pwm,
  ``output_logic``). The companion drives no throttle stick, so ArduCopter sits at zero
  throttle: disarmed SHUT_DOWN -> the minimum PWM (RC3_MIN..RC3_MAX range while MOT_PWM_MIN/MAX
  are 0), armed GROUND_IDLE -> min + MOT_SPIN_ARM x range. [AP-SV-7]
* Outputs nothing drives (function 0 and the rest) send no pulses: PWM 0, as SRV_Channel's
  constructor leaves them ("start with all pwm at zero"). [AP-SV-5]
* ``SRV_Channels::find_channel`` (SRV_Channel_aux.cpp): the first output (0-based) with a
  function. [AP-SV-6]

Parameters SERVOn_FUNCTION (default 0), SERVOn_MIN/MAX/TRIM (1100/1900/1500) and
SERVOn_REVERSED (0) come from SRV_Channel.cpp ``var_info``; they are read live through
``param(name)``. Channels are 0-based here as in ArduPilot's C++ and Lua API (``chan``),
1-based in parameter names [AP-SV-8].
"""

from __future__ import annotations

from collections.abc import Callable

from autopilot.vehicle.actuators import pwm_to_controls
from autopilot.vehicle.airframe import Airframe
from sitl.flight_controller.srv_channels import SrvChannels

NUM_SERVO_CHANNELS = 16
K_NONE = 0
K_MANUAL = 1
K_MOTOR1, K_MOTOR8 = 33, 40
K_RCIN1, K_RCIN16 = 51, 66
K_SCRIPTING1, K_SCRIPTING16 = 94, 109
SCHED_LOOP_RATE_DEFAULT = 400  # Hz, ArduCopter's main loop (AP_Scheduler SCHED_LOOP_RATE)
MOT_SPIN_ARM_DEFAULT = 0.10  # AP_MotorsMulticopter MOT_SPIN_ARM default
RC3_MIN_DEFAULT, RC3_MAX_DEFAULT = 1100, 1900  # RC_Channel.cpp MIN/MAX defaults
SERVO_DEFAULTS = {"FUNCTION": 0.0, "MIN": 1100.0, "MAX": 1900.0, "TRIM": 1500.0,
                  "REVERSED": 0.0}  # SRV_Channel.cpp var_info


def servo_parameters() -> list[tuple[str, float]]:
    """(name, default) of every SERVOn_ parameter, n = 1..16."""
    return [(f"SERVO{n}_{key}", value) for n in range(1, NUM_SERVO_CHANNELS + 1)
            for key, value in SERVO_DEFAULTS.items()]


class ServoOutputs:
    """The 16 servo outputs of ArduPilot.

    Parameters
    ----------
    param : callable
        ``param(name) -> float``, live parameter values (SERVOn_*, SCHED_LOOP_RATE,
        MOT_SPIN_ARM).
    radio_in : callable
        ``radio_in(chan) -> int``: RC input [us] of a 0-based input channel.
    """

    def __init__(self, param: Callable[[str], float], radio_in: Callable[[int], int],
                 frame_motors: Callable[[], int] = lambda: 0) -> None:
        self.param = param
        self.radio_in = radio_in
        self.frame_motors = frame_motors  # motors of FRAME_CLASS (0: undefined frame)
        self.armed = False  # ArduCopter's motors armed (Motor outputs only)
        self.srv = self._srv_channels()  # Script and other free outputs
        self._loops_done_us = 0  # us since boot, main loops run so far

    def _srv_channels(self) -> SrvChannels:
        def known(name: str) -> float | None:
            try:
                return self.param(name)
            except KeyError:  # SERVO17..32: this board has 16 outputs
                return None

        return SrvChannels.from_parameters(known, self.loop_period_us())

    def reconfigure(self) -> None:
        """SERVOn_* changed: the free outputs start again (ArduPilot reads them at boot)."""
        stop = self.srv.emergency_stop
        self.srv = self._srv_channels()
        self.srv.emergency_stop = stop

    # -- what the Lua host's SRV_Channels bindings drive (sitl.flight_controller.scripting) ---

    @property
    def emergency_stop(self) -> bool:
        """SRV_Channels::get_emergency_stop()."""
        return self.srv.emergency_stop

    @emergency_stop.setter
    def emergency_stop(self, value: bool) -> None:
        self.srv.emergency_stop = value

    def set_output_scaled(self, function: int, value: float) -> None:
        """SRV_Channels::set_output_scaled."""
        self.srv.set_output_scaled(function, value)

    def set_range(self, function: int, high: int) -> None:
        """SRV_Channel::set_range for the function's outputs."""
        self.srv.set_range(function, high)

    def set_angle(self, function: int, high: int) -> None:
        """SRV_Channel::set_angle for the function's outputs."""
        self.srv.set_angle(function, high)

    def loop_period_us(self) -> int:
        """AP_Scheduler::get_loop_period_us() from SCHED_LOOP_RATE [us]."""
        return int(1e6 // max(1.0, float(self.param("SCHED_LOOP_RATE"))))

    def main_loops(self, now_ms: int) -> None:
        """Run ``SRV_Channels::calc_pwm`` for every main loop due up to ``now_ms``."""
        period = self.loop_period_us()
        due = (now_ms * 1000) // period - self._loops_done_us // period
        for _ in range(min(due, 65536)):
            self.srv.calc_pwm()
        self._loops_done_us = (now_ms * 1000) // period * period

    def next_loop_ms(self) -> int | None:
        """When the next main loop matters (an override counts down), None when none does."""
        if not any(self.srv.overridden(c) for c in range(NUM_SERVO_CHANNELS)):
            return None
        period = self.loop_period_us()
        return ((self._loops_done_us // period + 1) * period + 999) // 1000

    def _param_function(self, chan: int) -> int:
        return int(self.param(f"SERVO{chan + 1}_FUNCTION"))

    def function(self, chan: int) -> int:
        """The function of the 0-based output ``chan``: SERVOn_FUNCTION, or MotorN where the
        frame's motor N has no output and output N is unassigned (0): AP_MotorsMatrix gives
        each motor its default output with ``SRV_Channels::set_aux_channel_default``, which
        fails when that output already has another function. ArduPilot does this at boot
        (FRAME_CLASS and SERVOn_FUNCTION need a reboot); the SITL applies it at once."""
        function = self._param_function(chan)
        if function == K_NONE and chan < self.frame_motors():
            motor = K_MOTOR1 + chan
            if all(self._param_function(c) != motor for c in range(NUM_SERVO_CHANNELS)):
                return motor
        return function

    def find_channel(self, function: int) -> int | None:
        """The first 0-based output with ``function``, None when none has it."""
        for chan in range(NUM_SERVO_CHANNELS):
            if self.function(chan) == function:
                return chan
        return None

    def missing_motor(self) -> int | None:
        """The first motor (1-based) of the frame without an output, None when all have one
        (AP_MotorsMulticopter::arming_checks "no SERVOx_FUNCTION set to Motor%u")."""
        for i in range(min(self.frame_motors(), K_MOTOR8 - K_MOTOR1 + 1)):
            if self.find_channel(K_MOTOR1 + i) is None:
                return i + 1
        return None

    def set_output_pwm_chan_timeout(self, chan: int, pwm: int, timeout_ms: int,
                                    now_ms: int | None = None) -> None:
        """SRV_Channels::set_output_pwm_chan_timeout: hold ``pwm`` [us] on the 0-based output
        ``chan`` for ``timeout_ms`` (whole main loops) from ``now_ms`` (None: the main loops
        already run up to now, as when the Lua host calls); no effect on an output that
        follows an input or ArduCopter's mixer, which write it every loop."""
        if now_ms is not None:
            self.main_loops(now_ms)
        self.srv.set_output_pwm_chan_timeout(int(chan), int(pwm), int(timeout_ms))

    def overridden(self, chan: int) -> bool:
        """True while a scripted override holds the 0-based output ``chan``."""
        return self.srv.overridden(chan)

    def pwm(self, chan: int, now_ms: int) -> int:
        """The PWM [us] the 0-based output ``chan`` sends now; 0 for no pulses."""
        function = self.function(chan)
        if K_RCIN1 <= function <= K_RCIN16:
            return self.radio_in(function - K_RCIN1)  # passthrough, armed or not
        if function == K_MANUAL:
            return self.radio_in(chan)
        if K_MOTOR1 <= function <= K_MOTOR8 and not self.srv.overridden(chan):
            return self._motor_pwm()  # the mixer writes every loop: back after the override
        return self.srv.output_pwm(chan)

    def _motor_pwm(self) -> int:
        low, high = RC3_MIN_DEFAULT, RC3_MAX_DEFAULT
        if not self.armed:
            return low
        spin = min(1.0, max(0.0, float(self.param("MOT_SPIN_ARM"))))
        return int(low + spin * (high - low))

    def all_pwm(self, now_ms: int) -> list[int]:
        """PWM [us] of the 16 outputs (SERVO_OUTPUT_RAW servo1..16_raw)."""
        return [self.pwm(c, now_ms) for c in range(NUM_SERVO_CHANNELS)]


def servo_controls(pwm: list[int], airframe: Airframe) -> tuple[float, ...]:
    """Normalised controls the vehicle's actuators follow for the 16 output PWMs [us].

    Output ``ch.channel`` (1-based) of the airframe's ``outputs:`` drives that actuator. A
    PWM outside the actuator's pwm_min..pwm_max saturates at the end it passed (the ESC or
    servo range); no pulses (0) stop a fan and leave a tilt servo at its trim (unpowered
    hold, the servo's own behaviour, not ArduPilot's).
    """
    by_channel: dict[int, float] = {}
    for i, ch in enumerate(airframe.outputs):
        value = pwm[ch.channel - 1] if 1 <= ch.channel <= NUM_SERVO_CHANNELS else 0
        if value <= 0:
            value = (ch.pwm_max if ch.reversed else ch.pwm_min) if i < 2 else ch.pwm_trim
        by_channel[ch.channel] = min(max(float(value), ch.pwm_min), ch.pwm_max)
    controls = pwm_to_controls(by_channel, airframe)
    assert controls is not None  # every mapped channel is in by_channel
    return tuple(min(1.0, max(0.0 if i < 2 else -1.0, c)) for i, c in enumerate(controls))
