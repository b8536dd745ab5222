"""dualduct autopilot: the companion-computer controller for the dual-duct tilting-fan VTOL.

The sub-packages, from the thesis math outwards to the processes around it:

* :mod:`autopilot.vehicle`: the airframe (parameters, limits, output channels) and the
  normalised actuator mapping;
* :mod:`autopilot.control`: the thesis control model, the laws behind
  ``update(t, state, reference) -> ControlOutput``, allocation and hover trim;
* :mod:`autopilot.mission`: mission files, reference trajectories, ``.plan`` import;
* :mod:`autopilot.link`: MAVLink: the endpoint, signing, tlogs, state input, output
  profiles, the command client;
* :mod:`autopilot.flight`: the autopilot process: phases, control step, failsafe, metrics;
* :mod:`autopilot.logs`: reading flight logs (tlog, DataFlash, ULog) into time series;
* :mod:`autopilot.analysis`: shadow replay, reports and plots, the thesis reproduction;
* :mod:`autopilot.tools`: the fault proxy, log re-publishing, ``dualduct sim``'s children;
* :mod:`autopilot.cli`: the ``dualduct`` command.

Plain data (:mod:`autopilot.types`), the one frame converter (:mod:`autopilot.frames`),
flat-earth geodesy and the YAML reader (:mod:`autopilot.config`) sit at the top. Nothing here
imports the simulator (:mod:`sitl`) at module level: a companion computer runs without it.
"""

__version__ = "0.1.0"
