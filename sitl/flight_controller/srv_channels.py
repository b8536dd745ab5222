"""ArduPilot's servo output stage as the Lua path uses it: functions, overrides, fallbacks.

A model of SRV_Channels / SRV_Channel (ArduPilot libraries/SRV_Channel, the stored master) for
what ``dualduct.lua`` calls, with the firmware's rules ([rule] ids:
docs/firmware/ardupilot.md):

* :meth:`SrvChannels.find_channel`: the lowest channel whose SERVOn_FUNCTION is the function
  (SRV_Channels::find_channel); [AP-SV-6]
* :meth:`SrvChannels.set_output_pwm_chan_timeout`: the PWM overrides the channel for
  ``ceil(timeout_ms * 1000 / loop_period_us)`` main loops, at most 65535
  (SRV_Channels::set_output_pwm_chan_timeout); a channel that had no raw PWM before has its
  have_pwm_mask bit cleared again, so it returns to its function's output when the override
  expires; [AP-SV-2]
* :meth:`SrvChannels.calc_pwm`, once per main loop: counts the override down and, once it has
  expired, computes the channel's PWM from its function's scaled output (SRV_Channels::calc_pwm,
  SRV_Channel::calc_pwm), unless the channel holds a raw PWM (have_pwm_mask), which it then
  keeps: what older firmware does after every override, hence the script's
  ``set_output_scaled`` after each one; [AP-SV-3]
* :meth:`SrvChannels.set_output_scaled` clears the function's channels' have_pwm_mask bits
  (SRV_Channels::set_output_scaled); :meth:`set_range` / :meth:`set_angle` give the function
  a range or angle type (SRV_Channel::set_range / set_angle); PWM from a scaled value follows
  SRV_Channel::pwm_from_range / pwm_from_angle (integer truncation included). A fresh channel
  holds PWM 0, no pulses (SRV_Channel constructor: "start with all pwm at zero"). [AP-SV-4, AP-SV-5]

The SITL personality builds one from its SERVOn_* parameters, calls :meth:`calc_pwm` once per
main loop and reads :meth:`output_pwm`. Channels are 0-based, as in the bindings.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

NUM_SERVO_CHANNELS = 32  # the bindings' channel range 0..NUM_SERVO_CHANNELS-1 (bindings.desc)
MAX_OVERRIDE_LOOPS = 0xFFFF  # constrain_int32(loop_count, 0, UINT16_MAX)


@dataclass(frozen=True)
class ServoChannel:
    """The SERVOn_* parameters of one output."""

    function: int  # SERVOn_FUNCTION (94..109: Script1..16)
    pwm_min: int  # us, SERVOn_MIN
    pwm_max: int  # us, SERVOn_MAX
    pwm_trim: int  # us, SERVOn_TRIM
    reversed: bool = False  # SERVOn_REVERSED


@dataclass
class _Output:
    params: ServoChannel
    pwm: int = 0  # us, output_pwm; 0 until something sets it
    have_pwm: bool = True  # have_pwm_mask bit, set at construction
    override_loops: int = 0  # override_counter
    override_active: bool = False


@dataclass
class _FunctionOutput:
    scaled: float = 0.0  # functions[function].output_scaled
    angle: bool = False  # type_angle
    high_out: int = 0  # range or angle of the scaled value


class SrvChannels:
    """The servo outputs of an ArduPilot flight controller (see the module docstring).

    Parameters
    ----------
    channels : mapping of int to ServoChannel
        0-based channel -> its SERVOn_* parameters (channels left out have no function).
    loop_period_us : int
        The main loop period [us] (AP::scheduler().get_loop_period_us(); 2500 at 400 Hz).
    release_after_override : bool
        True (the stored master): an override of a channel without raw PWM leaves none behind;
        False: older firmware, whose set_output_pwm_chan_timeout leaves have_pwm_mask set, so
        the channel holds the override's PWM after it expires.
    """

    def __init__(self, channels: Mapping[int, ServoChannel], loop_period_us: int = 2500,
                 release_after_override: bool = True) -> None:
        if loop_period_us <= 0:
            raise ValueError("loop_period_us must be positive")
        self.loop_period_us = loop_period_us
        self.release_after_override = release_after_override
        self.emergency_stop = False  # SRV_Channels::get_emergency_stop()
        self._outputs = {ch: _Output(p) for ch, p in sorted(channels.items())
                         if 0 <= ch < NUM_SERVO_CHANNELS}
        self._functions: dict[int, _FunctionOutput] = {}

    @classmethod
    def from_parameters(cls, get_param: Callable[[str], float | None],
                        loop_period_us: int = 2500) -> SrvChannels:
        """The outputs whose SERVOn_FUNCTION is set (not 0), from SERVOn_* parameters.

        Parameters
        ----------
        get_param : callable (str) -> float or None
            The flight controller's parameters; a missing SERVOn_MIN/MAX/TRIM/REVERSED takes
            ArduPilot's default (1100, 1900, 1500, 0: SRV_Channel var_info).
        loop_period_us : int
            The main loop period [us].
        """
        channels = {}
        for n in range(1, NUM_SERVO_CHANNELS + 1):
            function = get_param(f"SERVO{n}_FUNCTION")
            if not function:
                continue

            def value(name: str, default: float, n: int = n) -> int:
                v = get_param(f"SERVO{n}_{name}")
                return int(default if v is None else v)

            channels[n - 1] = ServoChannel(int(function), value("MIN", 1100), value("MAX", 1900),
                                           value("TRIM", 1500), bool(value("REVERSED", 0)))
        return cls(channels, loop_period_us)

    def find_channel(self, function: int) -> int | None:
        """The lowest 0-based channel with ``function``, None when no channel has it."""
        for ch, out in self._outputs.items():
            if out.params.function == function:
                return ch
        return None

    def set_output_pwm_chan_timeout(self, chan: int, pwm: int, timeout_ms: int) -> None:
        """Override channel ``chan`` with ``pwm`` [us] for ``timeout_ms`` (in whole loops)."""
        out = self._outputs.get(chan)
        if out is None:  # a channel without parameters: the firmware writes it, nobody reads
            return
        loops = (timeout_ms * 1000 + self.loop_period_us - 1) // self.loop_period_us
        out.override_loops = min(max(loops, 0), MAX_OVERRIDE_LOOPS)
        out.override_active = True
        had_pwm = out.have_pwm
        out.pwm = pwm & 0xFFFF
        # set_output_pwm sets the bit; the master clears it again when it was clear before
        out.have_pwm = had_pwm if self.release_after_override else True

    def set_output_scaled(self, function: int, value: float) -> None:
        """The function's scaled output; its channels leave any raw PWM they held."""
        self._function(function).scaled = float(value)
        for out in self._outputs.values():
            if out.params.function == function:
                out.have_pwm = False

    def set_range(self, function: int, high: int) -> None:
        """Scaled values of ``function`` are 0..high (thrust-like)."""
        f = self._function(function)
        f.angle, f.high_out = False, high & 0xFFFF

    def set_angle(self, function: int, high: int) -> None:
        """Scaled values of ``function`` are -high..high around the trim (servo-like)."""
        f = self._function(function)
        f.angle, f.high_out = True, high & 0xFFFF

    def calc_pwm(self) -> None:
        """One main loop: count overrides down and compute the outputs that are free."""
        for out in self._outputs.values():
            if out.override_loops == 0:
                out.override_active = False
            else:
                out.override_active = True
                out.override_loops -= 1
            if out.have_pwm or out.override_active:
                continue
            out.pwm = self._pwm_from_scaled(out.params, self._function(out.params.function))

    def output_pwm(self, chan: int) -> int:
        """The PWM [us] channel ``chan`` puts out now (0: no pulses)."""
        out = self._outputs.get(chan)
        return out.pwm if out is not None else 0

    def overridden(self, chan: int) -> bool:
        """True while an override holds channel ``chan``."""
        out = self._outputs.get(chan)
        return out is not None and (out.override_active or out.override_loops > 0)

    def _function(self, function: int) -> _FunctionOutput:
        return self._functions.setdefault(function, _FunctionOutput())

    @staticmethod
    def _pwm_from_scaled(p: ServoChannel, f: _FunctionOutput) -> int:
        lo, hi, trim = p.pwm_min, p.pwm_max, p.pwm_trim
        high = f.high_out
        if f.angle:  # SRV_Channel::pwm_from_angle
            if high == 0:
                return trim
            v = -f.scaled if p.reversed else f.scaled
            v = min(max(v, -high), high)
            if v > 0:
                return trim + int(v * (hi - trim) / high)
            return trim - int(-v * (trim - lo) / high)
        if hi <= lo or high == 0:  # SRV_Channel::pwm_from_range
            return lo
        v = min(max(f.scaled, 0.0), float(high))
        if p.reversed:
            v = high - v
        return lo + int(v * (hi - lo) / high)
