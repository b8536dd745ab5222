"""What the autopilot ships for flight controllers to run: ArduPilot's Lua output driver.

:mod:`autopilot.fc_files.ardupilot_lua` holds the path of ``ardupilot/dualduct.lua`` (package data)
and the parameters it needs; ``dualduct firmware ardupilot-lua --out DIR`` installs both
(:mod:`autopilot.cli.firmware`), and the SITL's ``ardupilot-copter`` personality runs the same
file (:mod:`sitl.flight_controller.scripting`).
"""
