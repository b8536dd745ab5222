"""ArduPilot's RC input stage: RC_CHANNELS_OVERRIDE and a receiver into 16 ``radio_in`` values.

Rules (ArduPilot source, file and function; [rule] ids: docs/firmware/ardupilot.md):

* Overrides are taken only from the ground station, SYSID_MYGCS
  (libraries/GCS_MAVLink/GCS_Common.cpp, ``GCS_MAVLINK::handle_rc_channels_override``: returns
  unless ``gcs().sysid_is_gcs(msg.sysid)``; 4.6+ names the parameter MAV_GCS_SYSID). Only
  chan1..16 are read: chan17/18 of the message are never used. [AP-RC-1]
* chan1..8: every value but UINT16_MAX is set, so 0 releases the channel; chan9..16: 0 and
  UINT16_MAX are ignored and UINT16_MAX-1 releases (same function). [AP-RC-2]
* ``RC_Channel::has_override`` (libraries/RC_Channel/RC_Channel.cpp): no override when the
  value is 0; RC_OVERRIDE_TIME < 0 never times out, 0 disables overrides, else an override
  holds while ``now - last_override_time < RC_OVERRIDE_TIME``. [AP-RC-3]
* ``RC_Channel::update``: override -> radio_in = override; else a receiver ever seen ->
  radio_in = receiver; else radio_in is left as it was. ``RC_Channels::read_input`` only runs
  the update on a new receiver frame or a new override. So with no receiver ever seen the
  last override value persists after the timeout (and after a release); with a receiver the
  channel returns to the receiver's value once the override has timed out. [AP-RC-4]
* RC_OPTIONS bit 1 "Ignore MAVLink Overrides" (RC_Channels_VarInfo.h ``_OPTIONS``). [AP-RC-5]

:class:`RcInputs` holds this state; time is the flight controller's ``millis()`` [ms]. The
receiver is simulated by :meth:`RcInputs.receiver_frame` (the SITL has none by default).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from autopilot.wire.protocol import RC_IGNORE_HIGH, RC_IGNORE_LOW, RC_RELEASE_HIGH

NUM_RC_CHANNELS = 16  # RC_Channels: NUM_RC_CHANNELS, what an override can reach
RC_OPTIONS_IGNORE_OVERRIDES = 1 << 1  # RC_OPTIONS bit 1: Ignore MAVLink Overrides


def override_values(msg: Any) -> dict[int, int]:
    """{0-based channel: value to set} of an RC_CHANNELS_OVERRIDE, ArduPilot's way.

    A value 0 means "release" (``set_override(i, 0)``); channels absent are ignored
    (GCS_Common.cpp, ``handle_rc_channels_override``).
    """
    out: dict[int, int] = {}
    for i in range(NUM_RC_CHANNELS):
        raw = int(getattr(msg, f"chan{i + 1}_raw"))
        if i < 8:
            if raw != RC_IGNORE_LOW:  # "a value of UINT16_MAX means to ignore this field"
                out[i] = raw
        elif raw not in (RC_IGNORE_HIGH, RC_IGNORE_LOW):  # "zero or UINT16_MAX: ignore"
            out[i] = 0 if raw == RC_RELEASE_HIGH else raw  # UINT16_MAX-1: back to the radio
    return out


class RcInputs:
    """The 16 RC input channels of ArduPilot with overrides, timeouts and a receiver.

    Parameters
    ----------
    param : callable
        ``param(name) -> float``: the live parameter value (RC_OVERRIDE_TIME, RC_OPTIONS,
        SYSID_MYGCS), read at each use so a PARAM_SET takes effect at once.
    """

    def __init__(self, param: Callable[[str], float]) -> None:
        self.param = param
        self.radio_in = [0] * NUM_RC_CHANNELS  # us; 0: never set (no pulses)
        self.override_value = [0] * NUM_RC_CHANNELS  # us; 0: no override
        self.last_override_ms = [0] * NUM_RC_CHANNELS
        self.receiver = [0] * NUM_RC_CHANNELS  # us, the receiver's last frame
        self.has_had_rc_receiver = False  # RC_Channels::_has_had_rc_receiver
        self.has_had_rc_override = False  # RC_Channels::has_had_rc_override()
        self.rejected_sysid = 0  # overrides dropped: not from SYSID_MYGCS
        self.gcs_seen_ms: int | None = None  # last traffic from SYSID_MYGCS (sysid_mygcs_seen)

    # -- overrides -------------------------------------------------------------------------

    def from_gcs(self, sysid: int) -> bool:
        """True when ``sysid`` is our ground station (GCS::sysid_is_gcs, SYSID_MYGCS)."""
        return sysid == int(self.param("SYSID_MYGCS"))

    def handle_override(self, msg: Any, now_ms: int) -> bool:
        """RC_CHANNELS_OVERRIDE received at ``now_ms``; False when dropped for its sender."""
        if not self.from_gcs(msg.get_srcSystem()):
            self.rejected_sysid += 1  # ArduPilot drops it silently; counted here for tests
            return False
        for chan, value in override_values(msg).items():
            self._set_override(chan, value, now_ms)
        self.gcs_seen_ms = now_ms
        self.read_input(now_ms, new_overrides=True)
        return True

    def _set_override(self, chan: int, value: int, now_ms: int) -> None:
        # RC_Channel::set_override: ignored when GCS overrides are disabled (RC_OPTIONS bit 1
        # and the "RC Override Enable" aux switch; only the parameter is modelled)
        if int(self.param("RC_OPTIONS")) & RC_OPTIONS_IGNORE_OVERRIDES:
            return
        self.last_override_ms[chan] = now_ms
        self.override_value[chan] = value
        self.has_had_rc_override = True

    def clear_overrides(self) -> None:
        """RC_Channels::clear_overrides: every override gone, radio_in not re-read (its
        comment: "we really should set has_new_overrides to true, and rerun read_input")."""
        self.override_value = [0] * NUM_RC_CHANNELS
        self.last_override_ms = [0] * NUM_RC_CHANNELS

    def has_override(self, chan: int, now_ms: int) -> bool:
        """RC_Channel::has_override with RC_OVERRIDE_TIME [s]."""
        if self.override_value[chan] == 0:
            return False
        timeout_s = float(self.param("RC_OVERRIDE_TIME"))
        if timeout_s < 0:
            return True  # "-1 will never timeout"
        if timeout_s == 0:
            return False  # "0 will disable RC overrides"
        return now_ms - self.last_override_ms[chan] < timeout_s * 1000.0

    def override_expiry_ms(self) -> int | None:
        """The earliest time an active override times out, None when none can.

        Only matters with a receiver: without one an expiry changes no ``radio_in`` (AP-RC-4).
        """
        timeout_s = float(self.param("RC_OVERRIDE_TIME"))
        if timeout_s <= 0:
            return None
        ends = [self.last_override_ms[c] + int(timeout_s * 1000.0)
                for c in range(NUM_RC_CHANNELS) if self.override_value[c] != 0]
        return min(ends) if ends else None

    # -- the receiver ----------------------------------------------------------------------

    def receiver_frame(self, pwm: dict[int, int], now_ms: int) -> None:
        """A frame from an RC receiver: {0-based channel: PWM [us]} (``hal.rcin``)."""
        for chan, value in pwm.items():
            if 0 <= chan < NUM_RC_CHANNELS:
                self.receiver[chan] = int(value)
        self.has_had_rc_receiver = True  # RC_Channels::read_input: hal.rcin->new_input()
        self.read_input(now_ms, new_overrides=False)

    def read_input(self, now_ms: int, new_overrides: bool) -> None:
        """RC_Channels::read_input / RC_Channel::update for every channel."""
        if not (self.has_had_rc_receiver or new_overrides):
            return
        for chan in range(NUM_RC_CHANNELS):
            if self.has_override(chan, now_ms):
                self.radio_in[chan] = self.override_value[chan]
            elif self.has_had_rc_receiver:
                self.radio_in[chan] = self.receiver[chan]
            # else: RC_Channel::update returns false, radio_in keeps its last value

    def refresh(self, now_ms: int) -> None:
        """The periodic read: with a receiver its frames keep coming, so expired overrides
        give way to it; without one nothing is read (RC_Channels::read_input returns)."""
        if self.has_had_rc_receiver:
            self.read_input(now_ms, new_overrides=False)
