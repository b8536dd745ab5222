"""``python tests/skewed_sitl.py SITL-ARGS``: the SITL with a personality ``skewed`` whose
LOCAL_POSITION_NED goes out (and is stamped) 3 ms after each ATTITUDE, through the core's
``stream_phases_ms`` seam, as a flight controller whose estimator outputs its position apart
from its attitude does. The state-pairing process tests fly against it."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from autopilot.wire.endpoint import mavlink  # noqa: E402
from sitl.flight_controller import personalities  # noqa: E402
from sitl.flight_controller.core import FlightController  # noqa: E402

POSITION_PHASE_MS = 3.0  # ms after the attitude's grid


class Skewed(FlightController):
    """The ideal core with its position stream's grid shifted."""

    name = "skewed"
    stream_phases_ms = {mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: POSITION_PHASE_MS}


if __name__ == "__main__":
    personalities.FIRMWARES["skewed"] = "skewed_sitl:Skewed"
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from sitl.cli import main

    sys.exit(main())
