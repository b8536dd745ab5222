"""Missions: what to fly and what counts as success.

* :mod:`~autopilot.mission.schema`: the mission YAML (airframe, initial pose, controller,
  segments, acceptance; the ``sim:`` block is the SITL's) -> a validated
  :class:`~autopilot.mission.schema.Mission`; errors name the file and the dotted field;
* :mod:`~autopilot.mission.initial`: the ``initial:`` block (the truth state at t = 0),
  validated once for the mission and the SITL's plant (shared vocabulary: the simulator may
  import it);
* :mod:`~autopilot.mission.references`: reference trajectories behind
  ``trajectory.update(t) -> Reference`` (minimum-jerk transitions, holds, the thesis helix,
  6-DOF waypoints) with analytic derivatives, NED and ZYX Euler angles;
* :mod:`~autopilot.mission.start`: the ``start:`` key: the reference placed at the pose
  measured at arming (``Mission.flown_from``), or a pinned mission refused beyond its
  tolerance (``Mission.start_refusal``);
* :mod:`~autopilot.mission.plan_import`: QGroundControl ``.plan`` and Mission Planner
  ``.waypoints`` files -> the same mission dictionary.

To add a segment kind: a class with ``duration``, ``at(tau) -> Reference`` and ``end()``
(:class:`~autopilot.mission.references.Segment`), then its YAML keys in ``schema._segments``.
"""
