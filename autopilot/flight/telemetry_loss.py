"""The autopilot's telemetry-loss failsafe: what to command while blind.

When the state is older than ``telemetry_timeout_s`` the controller cannot close the loop:
command the open-loop level-hover trim (thrust to carry the weight, tilts centred) and ramp the
thrust down slowly, so a vehicle that stays blind descends instead of climbing away or
dropping. Control resumes as soon as fresh state returns. (The SITL's own failsafe, for a
companion that falls silent, is :class:`sitl.flight_controller.core.FailsafeConfig`.)

How old the state is (:func:`blind`): by the wall clock against a flight controller that runs
in real time. Against a lockstep simulator, by the simulator's clock, as ROS nodes with
``use_sim_time`` time their watchdogs: while it waits for our answer or is itself held up by
a loaded machine, no simulated time passes and the vehicle cannot drift, so a wall-clock
watchdog would fly trim commands into a frozen world (and an ArduPilot Lua driver, which takes
every command it is sent, would fly them at the next step). Its clock is the newest boot stamp
it sent (:func:`fc_time_ms`: servo outputs and other streams go on while a telemetry-freeze
fault withholds the state). When nothing at all comes, simulated time may pass again once the
simulator has paced physics by the wall clock (after ``lockstep_timeout_s`` of our silence):
the wall clock then counts, that much later.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from autopilot.types import ActuatorCommand
from autopilot.vehicle.actuators import normalize
from autopilot.vehicle.airframe import Airframe


@dataclass(frozen=True)
class TelemetryLossConfig:
    """Telemetry-loss settings."""

    telemetry_timeout_s: float = 0.3  # s (wall clock) without a new state before acting
    ramp_down_s: float = 20.0  # s from hover thrust to zero


# messages whose time_usec is the flight controller's boot clock: PX4's hrt_absolute_time();
# ArduPilot's SERVO_OUTPUT_RAW AP_HAL::micros() (GCS_Common.cpp send_servo_output_raw), a
# uint32 that wraps every 71.6 min
_BOOT_USEC = frozenset({"ACTUATOR_OUTPUT_STATUS", "SERVO_OUTPUT_RAW"})
_USEC_WRAP = 2 ** 32


def fc_time_ms(msg: Any, near_ms: int) -> int | None:
    """The flight controller's boot clock [ms] that ``msg`` carries, None when it has none.

    Parameters
    ----------
    msg : pymavlink MAVLink_message
        From the flight controller.
    near_ms : int
        A recent boot time [ms] (the last state's): a wrapped uint32 ``time_usec`` is taken
        as the value nearest to it.
    """
    ms = getattr(msg, "time_boot_ms", None)
    if ms is not None:
        return int(ms)
    if msg.get_type() not in _BOOT_USEC:
        return None
    usec = int(msg.time_usec)
    if usec < _USEC_WRAP:
        usec += round((near_ms * 1000 - usec) / _USEC_WRAP) * _USEC_WRAP
    return usec // 1000


def blind(wall_since_state_s: float, fc_since_state_s: float, config: TelemetryLossConfig,
          lockstep_timeout_s: float | None) -> bool:
    """True when the last state is too old to close the loop on.

    Parameters
    ----------
    wall_since_state_s : float
        Wall time since the last new state arrived [s].
    fc_since_state_s : float
        The flight controller's newest stamp less its clock when the last state came [s].
    config : TelemetryLossConfig
    lockstep_timeout_s : float or None
        None for a flight controller in real time; for a lockstep simulator, the silence of
        ours [s wall] after which it paces physics by the wall clock.
    """
    timeout = config.telemetry_timeout_s
    if lockstep_timeout_s is None:
        return wall_since_state_s > timeout
    return fc_since_state_s > timeout or wall_since_state_s > lockstep_timeout_s + timeout


class TelemetryWatchdog:
    """How old the last state is, by the clock that counts (:func:`blind`).

    Parameters
    ----------
    config : TelemetryLossConfig
    lockstep_timeout_s : float or None
        As :func:`blind`'s.
    """

    def __init__(self, config: TelemetryLossConfig, lockstep_timeout_s: float | None) -> None:
        self.config = config
        self.lockstep_timeout_s = lockstep_timeout_s
        self.state_wall = 0.0  # s wall when the last new state arrived
        self.state_ms = -1  # ms, the FC's clock when the last state arrived
        self.fc_ms = -1  # ms, the newest boot stamp the flight controller sent

    def heard(self, msg: Any) -> None:
        """A message of the flight controller's: its stamp, if any, moves the clock on."""
        if self.lockstep_timeout_s is None:
            return  # a flight controller in real time: the wall clock alone counts
        stamp = fc_time_ms(msg, self.state_ms)
        if stamp is not None and stamp > self.fc_ms:
            self.fc_ms = stamp

    def rebooted(self, ms: int) -> None:
        """``time_boot_ms`` restarted at ``ms``: the new boot's clock."""
        self.fc_ms = ms

    def fresh_state(self, now: float, state_ms: int) -> None:
        """A new state arrived at wall time ``now`` [s], the flight controller's clock then
        at ``state_ms`` (its stamp plus its age: a sample's latency is no staleness)."""
        self.state_wall, self.state_ms = now, state_ms

    def blind(self, now: float) -> bool:
        """The last state is too old to close the loop on, at wall time ``now`` [s]."""
        return blind(now - self.state_wall, (self.fc_ms - self.state_ms) / 1000.0,
                     self.config, self.lockstep_timeout_s)


def telemetry_loss_command(airframe: Airframe, elapsed: float,
                           config: TelemetryLossConfig) -> ActuatorCommand:
    """Level-hover trim with thrust ramped down over ``ramp_down_s``.

    Parameters
    ----------
    airframe : Airframe
    elapsed : float
        Time since the failsafe started [s].
    config : TelemetryLossConfig
    """
    scale = max(0.0, 1.0 - max(elapsed, 0.0) / config.ramp_down_s)
    t = 0.5 * airframe.weight * scale
    return ActuatorCommand((t, t), (0.0, 0.0), (0.0, 0.0))


def trim_controls(airframe: Airframe, elapsed: float = 0.0,
                  config: TelemetryLossConfig | None = None) -> tuple[float, ...]:
    """:func:`telemetry_loss_command` as the normalised controls sent: the telemetry-loss
    failsafe, the abort's hold-trim, and what replaces an invalid controller output."""
    cmd = telemetry_loss_command(airframe, elapsed, config or TelemetryLossConfig())
    return normalize(cmd, airframe)
