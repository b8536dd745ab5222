"""Programs around a flight: the fault proxy and log re-publishing.

* :mod:`~autopilot.tools.proxy`: a UDP fault proxy (loss, delay, jitter, duplication,
  reordering, blackouts) between any two MAVLink peers;
* :mod:`~autopilot.tools.republish`: send a tlog's packets to a ground station with their
  recorded timing.

``dualduct sim``, which starts the SITL and the proxy as child programs, is
:mod:`harness.sim`; their lifetime, :mod:`autopilot.processes`.
"""
