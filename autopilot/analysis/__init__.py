"""What we learn from flights after the fact: shadow replay, reports, the thesis reproduction.

* :mod:`~autopilot.analysis.replay`: re-run the controller on a recorded flight (shadow mode)
  and compare its commands with the logged ones;
* :mod:`~autopilot.analysis.report`: tracking, settling, saturation, effort, rho_hat and loop
  timing of a log, with thesis-style plots (:mod:`~autopilot.analysis.plots`);
* :mod:`~autopilot.analysis.tilt_tracking`: commanded against achieved tilts where the log has
  the SITL's servo feedback;
* :mod:`~autopilot.analysis.reproduce`: the thesis's own simulations on the control model;
* :mod:`~autopilot.analysis.results`: results as JSON without NaN.

Every function here returns plain dictionaries; :mod:`autopilot.cli` prints them.
"""
