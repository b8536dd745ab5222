"""The MAVLink side: one endpoint, what we send on it and how we read what comes back.

Every module speaks MAVLink 2 with pymavlink's common dialect (``dialect.mavlink``, re-exported
by ``endpoint``); firmware conventions the dialect does not name are in ``protocol``.

=========== ==============================================================================
module      holds
=========== ==============================================================================
endpoint    ``MavLink``: send, queue/flush, record, recv, tlog, counters
dialect     pymavlink loaded as MAVLink 2, common dialect: ``mavlink``, ``mavutil``
codec       ``LeanCodec``: the per-period messages packed and parsed from pymavlink's classes
waits       ``SpinWait``: the adaptive spin-before-block wait; ``spin_seconds``, ``force_spin``
addresses   endpoint strings: ``parse_endpoint``, ``is_loopback``, ``free_udp_port``,
            ``LinkError``
signing     MAVLink 2 signing: ``load_signing_key``, ``key_file_exposed``, ``SigningGuard``
peer        ``PeerLock``: a ``udpin`` link answers only the flight controller
commands    ``CommandClient``: COMMAND_LONG with ACK and retries; ``CommandResult``,
            ``CommandError``
state_input ``StateAssembler``: ATTITUDE + LOCAL_POSITION_NED into a checked state
outputs     ``OutputProfile``: normalised controls as each firmware's actuator message
protocol    ``FORCE_ARM_DISARM``, PX4's custom-mode packing
tlog        ``TlogWriter``: MAVProxy/QGroundControl-compatible telemetry logs
=========== ==============================================================================

Units: as MAVLink sends them (``time_boot_ms`` [ms], NED [m, m/s], attitude [rad]); the
link's own times are wall-clock seconds (``time.monotonic``).

To add an output profile: a subclass of ``outputs.OutputProfile`` (encode, decode from a log,
wire values) registered in ``outputs.PROFILE_CLASSES``; the CLI offers it from there, and the
SITL's acceptance of its message goes in :mod:`sitl.firmware.intake`.
"""
