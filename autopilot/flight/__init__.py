"""Flying a mission: the autopilot process and what it keeps of a flight.

Start at :func:`autopilot.flight.run.fly` (a run folder from a mission and an endpoint) or
:class:`autopilot.flight.process.Flight` (one mission over an open link).

=========== ==============================================================================
module      holds
=========== ==============================================================================
run         ``fly``: one flight into a run folder (tlog, ``summary.json``, report)
process     ``Flight``, the I/O loop: heartbeat, routing, answers, watchdogs, failsafe
phases      ``Phase`` and ``FlightPhases``, the phase machine (connect ... done), no I/O
config      ``FlightConfig``: output profile, flight controller ids, timeouts, touchdown
step        ``control_step`` (shared with shadow replay) and ``FlightLog``
publish     the reference, adaptive-estimate and position-age messages of each control step
failsafe    ``trim_controls``: level trim, thrust ramped down, while blind
abort       ``LossOfControl`` and ``AbortConfig``: the loss-of-control abort and its action
metrics     tracking metrics and the acceptance verdict
=========== ==============================================================================

Units: SI, NED position [m] and velocity [m/s], Euler angles [rad]; the state's time [s] is
the flight controller's attitude stamp (simulation time in lockstep), mission time [s] is 0
at the first armed state, whose pose is the start the mission is flown from; timeouts in
:class:`~autopilot.flight.flight_config.FlightConfig` are wall-clock [s].

To change the sequence (a new phase, another arming rule): ``phases`` alone decides what to
ask the flight controller and when to move on; ``process`` only carries messages.
"""
