"""The MAVLink wire vocabulary both sides speak: the autopilot, the SITL and the harness.

Every module speaks MAVLink 2 with pymavlink's common dialect (``dialect.mavlink``, re-exported
by ``endpoint``); firmware conventions the dialect does not name are in ``protocol``. Nothing
here decides what to send or what an answer means: that is :mod:`autopilot.link` (the
autopilot's side) and :mod:`sitl.flight_controller` (the simulated flight controller's). This
package imports nothing of :mod:`autopilot.link`, :mod:`autopilot.flight`,
:mod:`autopilot.control` or :mod:`autopilot.analysis` (tests/test_layout.py).

=============== ==========================================================================
module          holds
=============== ==========================================================================
endpoint        ``MavLink``: send, queue/flush, record, recv, tlog, counters
dialect         pymavlink loaded as MAVLink 2, common dialect: ``mavlink``, ``mavutil``
codec           ``LeanCodec``: the per-period messages packed and parsed from pymavlink's
                classes
waits           ``SpinWait``: the adaptive spin-before-block wait; ``spin_seconds``,
                ``force_spin``
addresses       endpoint strings: ``parse_endpoint``, ``is_loopback``, ``free_udp_port``,
                ``LinkError``
signing         MAVLink 2 signing: ``load_signing_key``, ``key_file_exposed``, ``SigningGuard``
peer            ``PeerLock``: a ``udpin`` link answers only the flight controller
output_profiles ``OutputProfile``: normalised controls as each firmware's actuator message
protocol        ``FORCE_ARM_DISARM``, PX4's custom-mode packing, firmware versions
tlog_writer     ``TlogWriter``: MAVProxy/QGroundControl-compatible telemetry logs
=============== ==========================================================================

Units: as MAVLink sends them (``time_boot_ms`` [ms], NED [m, m/s], attitude [rad]); the
link's own times are wall-clock seconds (``time.monotonic``).

To add an output profile: a subclass of ``output_profiles.OutputProfile`` (encode, decode from
a log, wire values) registered in ``output_profiles.PROFILE_CLASSES``; the CLI offers it from
there, and the SITL's acceptance of its message goes in :mod:`sitl.flight_controller.intake`.
"""
