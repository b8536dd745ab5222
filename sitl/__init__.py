"""dualduct SITL: an independent plant of the dual-duct vehicle that plays the flight controller.

* :mod:`sitl.plant`: the Newton-Euler rigid body with its actuators and the loads of thesis
  (3.32)-(3.49), built from :mod:`sitl.plant_state` (the truth state),
  :mod:`sitl.dynamics` (the right-hand side and RK4 as pure functions),
  :mod:`sitl.actuator_dynamics` (lag, slew and range limits) and cross-checked by
  :mod:`sitl.wrench` (loads by effect);
* :mod:`sitl.sensors`: the noise, bias and latency of what is published;
* :mod:`sitl.environment`: the wind and the generalized disturbance d(t);
* :mod:`sitl.scenario`: the ``sim:`` and ``initial:`` blocks of a mission file;
* :mod:`sitl.clock`: simulation time as an integer count of physics steps;
* :mod:`sitl.flight_controller`: the PX4-like flight controller on MAVLink around the plant
  (streams, commands, actuator intake, the lockstep handshake, failsafe);
* :mod:`sitl.cli`: ``python -m sitl`` / ``dualduct sitl``, the SITL as a process.

None of them uses the autopilot's control, flight, link or analysis code, only the vocabulary
both sides share (types, frames, config, the airframe, :mod:`autopilot.wire`): the controller
is tested against physics it did not write. Flying the autopilot against it is
:mod:`harness`'s job. To add a physical effect, see :mod:`sitl.plant`; to add a flight-controller
personality, see :mod:`sitl.flight_controller`.
"""
