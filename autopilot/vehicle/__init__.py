"""The vehicle as the autopilot knows it: airframe parameters and the actuator mapping.

* :mod:`~autopilot.vehicle.airframe`: :class:`~autopilot.vehicle.airframe.Airframe` (mass,
  inertia, pivot geometry, fan constants, actuator limits, output channels), loaded and
  validated from ``airframes/<name>.yaml`` or a path; errors name the file and the field.
  Units: SI, angles in degrees in YAML and radians in the dataclass. The geometry's input
  matrix N (3.73) lives here because the loader rejects geometries where N is singular.
* :mod:`~autopilot.vehicle.actuators`: physical commands (N, rad) <-> normalised controls
  [T1, T2, alpha1, alpha2, beta1, beta2] (thrust 0..1, tilts -1..1) <-> PWM and PX4's
  actuator-set range.

To add an airframe, copy ``airframes/default.yaml``, comment every value you assume, and fly
``dualduct trim --airframe PATH`` first.
"""
