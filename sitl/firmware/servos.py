"""ArduPilot's servo output stage: SERVOn_FUNCTION decides what each of the 16 outputs carries.

Rules (ArduPilot source; /work/notes/ardupilot-rules.md R17-R20, R22):

* RCIN passthrough: ``SRV_Channel::output_ch`` (libraries/SRV_Channel/SRV_Channel_aux.cpp)
  copies ``rc().channel(function - k_rcin1)->get_radio_in()`` to an output whose function is
  RCIN1..RCIN16 (51..66), and the input of the same number for k_manual (1). There is no
  arming check: the output follows its input armed or not. Only an output whose
  SERVOn_FUNCTION says so follows an input.
* Script1..16 (94..109): driven only by ``SRV_Channels::set_output_pwm_chan_timeout``
  (SRV_Channels.cpp): the PWM holds for ceil(timeout / loop period) scheduler loops; at the
  timeout the override ends, and a Script output, which nothing else drives, keeps its last
  PWM ("checking had_pwm means the PWM will not change after the timeout"). A timeout of 0
  clears the override at once.
* Motor1..8 (33..40): ArduCopter's own mixer (AP_MotorsMulticopter::output_to_pwm,
  ``output_logic``). The companion drives no throttle stick, so ArduCopter sits at zero
  throttle: disarmed SHUT_DOWN -> the minimum PWM (RC3_MIN..RC3_MAX range while MOT_PWM_MIN/MAX
  are 0), armed GROUND_IDLE -> min + MOT_SPIN_ARM x range.
* Outputs nothing drives (function 0 and the rest) send no pulses: PWM 0, as SRV_Channel's
  constructor leaves them ("start with all pwm at zero").
* ``SRV_Channels::find_channel`` (SRV_Channel_aux.cpp): the first output (0-based) with a
  function.

Parameters SERVOn_FUNCTION (default 0), SERVOn_MIN/MAX/TRIM (1100/1900/1500) and
SERVOn_REVERSED (0) come from SRV_Channel.cpp ``var_info``; they are read live through
``param(name)``. Channels are 0-based here as in ArduPilot's C++ and Lua API (``chan``),
1-based in parameter names.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from autopilot.vehicle.actuators import pwm_to_controls
from autopilot.vehicle.airframe import Airframe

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
        self.script_pwm = [0] * NUM_SERVO_CHANNELS  # us, the last scripted PWM (0: none)
        self.script_until_ms: list[int | None] = [None] * NUM_SERVO_CHANNELS  # override end
        self.armed = False  # ArduCopter's motors armed (Motor outputs only)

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
                                    now_ms: int) -> None:
        """SRV_Channels::set_output_pwm_chan_timeout: hold ``pwm`` [us] on the 0-based output
        ``chan`` for ``timeout_ms`` (rounded up to whole scheduler loops), from ``now_ms``.

        ArduPilot takes uint16 PWM and timeout (Lua's integer casts); out-of-range channels
        are ignored.
        """
        if not 0 <= chan < NUM_SERVO_CHANNELS:
            return
        loop_us = 1e6 / max(1.0, float(self.param("SCHED_LOOP_RATE")))
        loops = min(65535, math.ceil(int(timeout_ms) * 1000 / loop_us))
        self.script_pwm[chan] = int(pwm) & 0xFFFF
        self.script_until_ms[chan] = now_ms + int(math.ceil(loops * loop_us / 1000.0))

    def overridden(self, chan: int, now_ms: int) -> bool:
        """True while a scripted override holds the 0-based output ``chan``."""
        until = self.script_until_ms[chan]
        return until is not None and now_ms < until

    def next_expiry_ms(self, now_ms: int) -> int | None:
        """When the next scripted override ends (for the event schedule), None if none."""
        ends = [u for u in self.script_until_ms if u is not None and u > now_ms]
        return min(ends) if ends else None

    def pwm(self, chan: int, now_ms: int) -> int:
        """The PWM [us] the 0-based output ``chan`` sends now; 0 for no pulses."""
        function = self.function(chan)
        if K_RCIN1 <= function <= K_RCIN16:
            return self.radio_in(function - K_RCIN1)  # passthrough, armed or not
        if function == K_MANUAL:
            return self.radio_in(chan)
        if self.overridden(chan, now_ms):
            return self.script_pwm[chan]
        if K_MOTOR1 <= function <= K_MOTOR8:
            return self._motor_pwm()  # the mixer writes every loop: back after the override
        return self.script_pwm[chan]  # nothing else drives it: the last PWM stays (0: none)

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
