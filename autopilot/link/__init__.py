"""The autopilot's side of the link: commands it sends, the states it assembles, the FC's clock.

The wire itself (the endpoint, the dialect, signing, output profiles, tlogs) is
:mod:`autopilot.wire`, shared with the SITL; this package is what the autopilot does with it.

============== ===========================================================================
module         holds
============== ===========================================================================
command_client ``CommandClient``: COMMAND_LONG with ACK and retries; ``CommandResult``,
               ``CommandError``
state_input    ``StateAssembler``: ATTITUDE + LOCAL_POSITION_NED into a checked state
timesync       ``FcClock``: the flight controller's clock at reception, each state's age
============== ===========================================================================

Units: as MAVLink sends them (``time_boot_ms`` [ms], NED [m, m/s], attitude [rad]); the
link's own times are wall-clock seconds (``time.monotonic``).
"""
