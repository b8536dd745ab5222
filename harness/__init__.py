"""The harness: flies our autopilot against the simulator.

The one package that imports both sides, the autopilot (:mod:`autopilot`) and the simulated
vehicle and flight controller (:mod:`sitl`); neither of them imports it, except the ``dualduct``
commands that need the simulator, inside their functions (tests/test_layout.py).

* :mod:`harness.inprocess`: one flight in this process, the plant and the companion's control
  step without sockets (``fly_in_process``);
* :mod:`harness.sim`: ``dualduct sim``, the SITL (and the fault proxy) as child programs and
  the autopilot in this one, over UDP;
* :mod:`harness.campaign`: Monte Carlo campaigns of in-process flights and ``dualduct tune``
  (:mod:`harness.campaign.tuning`);
* :mod:`harness.sitl_command`: what the CLI needs of the simulator (the ``sitl`` command, the
  checks ``sim`` makes before it starts anything).
"""
