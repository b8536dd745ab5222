"""dualduct SITL: an independent plant of the dual-duct vehicle that plays the flight controller.

:mod:`sitl.plant` is the Newton-Euler rigid body with actuators (SPEC section 4),
:mod:`sitl.environment` the wind and the generalized disturbance d(t), :mod:`sitl.sensors`
the noise, bias and latency of what is published, :mod:`sitl.scenario` the ``sim:`` and
``initial:`` blocks of a mission file. None of them uses :mod:`autopilot.control.model`.
"""
