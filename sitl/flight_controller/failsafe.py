"""The offboard-loss failsafe and the SITL's own hold/land loop, with their settings.

Offboard loss (PX4 COM_OF_LOSS_T): armed in OFFBOARD (or driven by RC overrides) with no valid
command for ``offboard_loss_timeout_s`` of simulation time -> ``disarm`` (cut thrust and
disarm, the default), ``hold-trim`` (open-loop level hover trim) or ``land`` (level, thrust
from a descent-rate loop on the measured vertical speed, disarm on touchdown). It clears when
valid commands return. The same loop flies the vehicle when it is armed in the air outside
OFFBOARD without RC overrides: AUTO.LAND lands, any other mode holds the trim.

Its settings are :class:`~sitl.flight_controller.failsafe_config.FailsafeConfig`, a module of
their own so that the scenario, which reads them from the mission, imports no flight
controller.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from autopilot.wire.endpoint import mavlink
from sitl.flight_controller.failsafe_config import FailsafeConfig

if TYPE_CHECKING:
    from autopilot.vehicle.airframe import Airframe
    from sitl.clock import SimClock
    from sitl.flight_controller.commander import Commander
    from sitl.flight_controller.intake import SetpointStream
    from sitl.flight_controller.outputs import Outputs
    from sitl.flight_controller.reporting import Counters
    from sitl.plant import Plant

M = mavlink
OWN_CONTROL_PERIOD_S = 0.01  # s sim time, 100 Hz hold/land loop
DESCENT_GAIN = 2.0  # thrust fraction of the hover trim per g of vertical-speed error


def hover_thrust(airframe: Airframe) -> float:
    """Normalised thrust per duct that carries the weight, level, at most 1."""
    return min(1.0, airframe.weight / 2.0 / airframe.thrust.maximum)


def descent_thrust(hover: float, vz: float, descent_m_s: float, gravity: float) -> float:
    """Normalised thrust per duct of the descent-rate loop, within 0..1.

    Parameters
    ----------
    hover : float
        Hover trim thrust, normalised.
    vz : float
        Measured vertical speed [m/s], NED (positive down).
    descent_m_s : float
        Commanded descent rate [m/s].
    gravity : float
        Gravity [m/s^2]: the error is scaled to a fraction of the weight.
    """
    thrust = hover * (1.0 + DESCENT_GAIN * (vz - descent_m_s) / gravity)
    return min(1.0, max(0.0, thrust))


class Failsafe:
    """Offboard-loss deadline, its action, and the SITL's own hold/land loop.

    Parameters
    ----------
    config : FailsafeConfig
        Timeout, action and descent rate.
    commander : Commander
        Arming state, disarm and announcements.
    stream : SetpointStream
        The companion's valid actuator stream.
    outputs : Outputs
        What the own loop drives.
    plant : Plant
        Ground contact and vertical speed of the land loop.
    airframe : Airframe
        Hover trim and gravity.
    clock : SimClock
        Simulation time.
    counters : Counters
        Counts the failsafes.
    """

    def __init__(self, config: FailsafeConfig, commander: Commander, stream: SetpointStream,
                 outputs: Outputs, plant: Plant, airframe: Airframe, clock: SimClock,
                 counters: Counters) -> None:
        self.config = config
        self.commander = commander
        self.status = commander.status
        self.stream = stream
        self.outputs = outputs
        self.plant = plant
        self.gravity = airframe.gravity
        self.hover = hover_thrust(airframe)
        self.clock = clock
        self.counters = counters
        self._own_steps = clock.steps(OWN_CONTROL_PERIOD_S)
        self._own_next = 0  # physics step of the own loop's next run

    def deadline(self) -> int | None:
        """Physics step at which offboard loss triggers, None when it cannot."""
        s = self.status
        if not (s.armed and (s.mode.offboard or s.rc_override)) or s.failsafe_active:
            return None
        return self.stream.loss_deadline

    def next_event(self) -> int | None:
        """The next step the failsafe or the own loop needs, None when neither does."""
        deadline = self.deadline()
        if self.own_control_active() and (deadline is None or self._own_next < deadline):
            return self._own_next
        return deadline

    def on_step(self, step: int) -> None:
        """At physics step ``step``: trigger on offboard loss, run the own loop when due."""
        deadline = self.deadline()
        if deadline is not None and step >= deadline:
            self.trigger()
        if self.own_control_active() and step >= self._own_next:
            self.own_control()
            self._own_next = step + self._own_steps

    def trigger(self) -> None:
        """Offboard lost: the configured action, announced."""
        self.status.failsafe_active = True
        self.counters.failsafes += 1
        action = self.config.action
        if action == "disarm":
            self.commander.disarm("Failsafe: offboard lost, thrust cut, disarmed",
                                  M.MAV_SEVERITY_CRITICAL)
        else:
            self.commander.reporter.statustext(M.MAV_SEVERITY_CRITICAL,
                                               f"Failsafe: offboard lost, {action}")
            self._own_next = self.clock.step
            self.own_control()
        self.commander.announce()

    def regained(self) -> None:
        """A valid command came back: the failsafe clears."""
        self.status.failsafe_active = False
        self.commander.reporter.statustext(M.MAV_SEVERITY_INFO, "Offboard control regained")

    def own_control_active(self) -> bool:
        """True when the SITL itself drives the outputs: failsafe hold/land, or armed in the
        air outside OFFBOARD without RC overrides."""
        s = self.status
        if not s.armed:
            return False
        if s.failsafe_active:
            return self.config.action != "disarm"
        return not s.mode.offboard and not s.rc_override and not self.plant.on_ground

    def own_control(self) -> None:
        """Open-loop level hover trim, or a descent-rate loop that lands and disarms."""
        s = self.status
        landing = (self.config.action == "land") if s.failsafe_active else s.mode.landing
        if not landing:
            self.outputs.apply((self.hover, self.hover, 0.0, 0.0, 0.0, 0.0))
            return
        if self.plant.on_ground and self.clock.step > 0:
            self.commander.disarm("Landed, disarmed")
            self.commander.announce()
            return
        vz = self.plant.vehicle_state().velocity[2]
        thrust = descent_thrust(self.hover, vz, self.config.land_descent_m_s, self.gravity)
        self.outputs.apply((thrust, thrust, 0.0, 0.0, 0.0, 0.0))
