"""The flight controller the SITL plays around the plant: a PX4-like firmware on MAVLink.

Interface: build a :class:`sitl.flight_controller.core.FlightController` from a
:class:`~sitl.plant.Plant`, its :class:`~autopilot.vehicle.airframe.Airframe`, the companion's
:class:`~autopilot.wire.endpoint.MavLink` and any GCS links, with ``lockstep`` and a
:class:`sitl.flight_controller.failsafe_config.FailsafeConfig`; call ``run(duration)`` (simulation
time [s]) and ``summary()``; ``stop()`` from a signal handler. :mod:`sitl.cli` does exactly this.

On the wire it is system 1, component 1, booting disarmed in AUTO.LOITER. It publishes state
and status streams per link, answers commands with COMMAND_ACK, obeys normalised actuator
commands [T1, T2, alpha1, alpha2, beta1, beta2] when armed in OFFBOARD (RC overrides in any
mode), rejects and reports bad ones, and runs PX4's offboard-loss failsafe.

Lockstep handshake, in short (:mod:`~sitl.flight_controller.lockstep` has the rules): after
publishing the state of time t the SITL waits; the companion's first actuator command answering that
state (same ``time_usec``, or the first unstamped one of a later read of the link than the
one that drew the state) advances the plant one control period
(the ATTITUDE / LOCAL_POSITION_NED interval) and the state of t + P goes out. Duplicates and
answers to older states are counted as stale and ignored; a lost state or answer is re-sent
after ``lockstep_resend_s``; after ``lockstep_timeout_s`` of silence physics is paced in real
time until the companion answers again.

Modules, one job each:

* :mod:`~sitl.flight_controller.core`: ``FlightController``, the wiring and the main loop;
* :mod:`~sitl.flight_controller.lockstep`: the clock handshake and real-time pacing (no sockets);
* :mod:`~sitl.flight_controller.streams`: stream tables per link and their publication schedule;
* :mod:`~sitl.flight_controller.telemetry`: the published messages, built from the plant;
* :mod:`~sitl.flight_controller.intake`: actuator messages to validated controls, rejection reasons;
* :mod:`~sitl.flight_controller.outputs`: the applied command and the plant's setpoint;
* :mod:`~sitl.flight_controller.commands`: COMMAND_LONG/INT with ACKs, parameter and time requests;
* :mod:`~sitl.flight_controller.commander`: arming, pre-arm checks and mode switches;
* :mod:`~sitl.flight_controller.modes`: flight modes and their PX4 encoding;
* :mod:`~sitl.flight_controller.status`: ``VehicleStatus`` and its HEARTBEAT;
* :mod:`~sitl.flight_controller.failsafe`: offboard loss, the own hold/land loop;
* :mod:`~sitl.flight_controller.failsafe_config`: their settings, ``FailsafeConfig``;
* :mod:`~sitl.flight_controller.reporting`: counters, rejection and signing reports, the exit
  summary;
* :mod:`~sitl.flight_controller.identity`: system and component ids, addressing;
* ArduCopter (``--firmware ardupilot-copter``): :mod:`~sitl.flight_controller.ardupilot` wires
  :mod:`~sitl.flight_controller.rc_input` (RC overrides, receiver),
  :mod:`~sitl.flight_controller.servos` (SERVOn_FUNCTION outputs),
  :mod:`~sitl.flight_controller.ardupilot_modes`,
  :mod:`~sitl.flight_controller.ardupilot_arming`, :mod:`~sitl.flight_controller.ardupilot_events`
  (EKF origin, GCS failsafe, auto disarm) and :mod:`~sitl.flight_controller.ardupilot_params`.
* :mod:`~sitl.flight_controller.scripting`: ArduPilot's Lua scripting (``ScriptHost``), which runs
  the shipped ``dualduct.lua`` for an ArduPilot personality;
* :mod:`~sitl.flight_controller.srv_channels`: ArduPilot's servo outputs (``SrvChannels``):
  functions, timed overrides and what a channel shows when one expires;
* :mod:`~sitl.flight_controller.px4` (with ``px4_params``, ``px4_commander``, ``px4_outputs``): the
  PX4 v1.13 and v1.14 personalities.

How to add a personality (e.g. ``px4.py``, ``ardupilot.py``): subclass
:class:`~sitl.flight_controller.core.FlightController`, keep its loop, the lockstep and the
publication, and swap the seams it names as class attributes:

* stream rules: ``companion_rates_hz`` and ``gcs_rates_hz``, {message id: default rate [Hz]};
  ``stream_phases_ms``, their grids' offsets; ``timer_ids``, the ids among them that are the
  firmware's own timers, no streams (ArduPilot's TIMESYNC request);
* arming checks and mode switches: ``commander_type``, a
  :class:`~sitl.flight_controller.commander.Commander` subclass overriding ``prearm_failure`` and,
  for another mode encoding, ``set_mode`` with its own mode class (the interface of
  :class:`~sitl.flight_controller.modes.FlightMode`: ``offboard``, ``landing``, ``name``,
  ``custom_mode``, ``base_mode``) and its own ``decode_mode_request``;
* actuator acceptance: ``acceptance_type``, an
  :class:`~sitl.flight_controller.intake.ActuatorAcceptance` subclass (``from_message``,
  ``from_do_set_actuator``, ``obeys``);
* the offboard signal: ``stream_type``, a :class:`~sitl.flight_controller.intake.SetpointStream`
  subclass whose ``fresh``/``loss_deadline`` say what keeps OFFBOARD alive (PX4's
  ``offboard_control_mode``: :class:`sitl.flight_controller.px4_outputs.OffboardSignal`);
* the offboard-loss failsafe: ``failsafe_type``, a
  :class:`~sitl.flight_controller.failsafe.Failsafe` subclass (its action, and whether the SITL
  flies the vehicle itself).

This package's door imports nothing, so :mod:`sitl.scenario` can import
:mod:`sitl.flight_controller.failsafe_config` without a circle.
"""
