"""dualduct autopilot: the companion-computer controller for the dual-duct tilting-fan VTOL.

The sub-packages, from the thesis math outwards to the processes around it:

* :mod:`autopilot.vehicle`: the airframe (parameters, limits, output channels) and the
  normalised actuator mapping;
* :mod:`autopilot.control`: the thesis control model, the laws behind
  ``update(t, state, reference) -> ControlOutput``, allocation and hover trim;
* :mod:`autopilot.mission`: mission files, reference trajectories, ``.plan`` import;
* :mod:`autopilot.wire`: the MAVLink wire vocabulary the autopilot and the SITL share: the
  endpoint, the dialect, signing, tlog writing, output profiles, firmware conventions;
* :mod:`autopilot.link`: the autopilot's side of the link: the command client, state input,
  the flight controller's clock;
* :mod:`autopilot.flight`: the autopilot process: phases, control step, failsafe, metrics;
* :mod:`autopilot.logs`: reading flight logs (tlog, DataFlash, ULog) into time series;
* :mod:`autopilot.analysis`: shadow replay, reports and plots, the thesis reproduction;
* :mod:`autopilot.tools`: the fault proxy and log re-publishing;
* :mod:`autopilot.fc_files`: what a real flight controller runs for us (ArduPilot's Lua
  driver and its parameters);
* :mod:`autopilot.cli`: the ``dualduct`` command.

Plain data (:mod:`autopilot.types`), the one frame converter (:mod:`autopilot.frames`),
flat-earth geodesy, the YAML reader (:mod:`autopilot.config`) and child-process lifetime
(:mod:`autopilot.processes`) sit at the top. Nothing here imports the simulator (:mod:`sitl`)
or the harness (:mod:`harness`) at module level: a companion computer runs without them.
"""

__version__ = "0.1.0"
