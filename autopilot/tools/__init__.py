"""Programs around a flight: the fault proxy, log re-publishing and ``dualduct sim``.

* :mod:`~autopilot.tools.proxy`: a UDP fault proxy (loss, delay, jitter, duplication,
  reordering, blackouts) between any two MAVLink peers;
* :mod:`~autopilot.tools.republish`: send a tlog's packets to a ground station with their
  recorded timing;
* :mod:`~autopilot.tools.sim`: start the SITL (and the proxy) as child programs and fly
  against them;
* :mod:`~autopilot.tools.processes`: starting and stopping those children, and making them
  die with their parent.
"""
