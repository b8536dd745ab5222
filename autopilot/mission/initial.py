"""The ``initial:`` block of a mission: the vehicle's truth state at t = 0, read in one place.

The mission schema (:mod:`autopilot.mission.schema`) takes its start pose from it and the
SITL's scenario (:mod:`sitl.scenario`) the plant's initial state, so both read the same keys
with the same bounds. It is shared vocabulary: it imports only :mod:`autopilot.config` and
:mod:`autopilot.types`, so the simulator may use it (``tests/test_layout.py``).

Keys, NED/FRD, all optional (on the ground at the origin, level, at rest)::

    initial:
      position_m: [0, 0, 0]     # m, NED, each within +-1e4; down <= 0 (the ground is z = 0)
      velocity_m_s: [0, 0, 0]   # m/s, NED, each within +-1000
      attitude_deg: [0, 0, 0]   # deg, roll, pitch, yaw (ZYX), each within +-180, |pitch| <= 90
      rates_deg_s: [0, 0, 0]    # deg/s, body FRD p, q, r, each within +-10000

What a flight needs beyond a valid state (pitch clear of the Euler singularity, an attitude the
airframe can hover at) depends on the airframe and the reference: the mission schema checks it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.config import Section
from autopilot.types import ZERO3, Vec3

_DEG = math.pi / 180.0
MAX_POSITION_M = 1e4  # m, per NED axis: the local flat-earth frame of a mission


@dataclass(frozen=True)
class InitialState:
    """Initial truth state; on the ground at the origin by default."""

    position_m: Vec3 = ZERO3  # m, NED (z < 0 is above the ground)
    velocity_m_s: Vec3 = ZERO3  # m/s, NED
    attitude_rad: Vec3 = ZERO3  # rad, roll, pitch, yaw (YAML: attitude_deg)
    rates_rad_s: Vec3 = ZERO3  # rad/s, body FRD (YAML: rates_deg_s)


def parse_initial(s: Section) -> InitialState:
    """Validate an ``initial:`` block; errors name the file and the field (``s``'s path).

    Raises
    ------
    autopilot.config.ConfigError
        An entry out of its range, a position below the ground, a pitch beyond +-90 deg or an
        unknown key.
    """
    position = s.vector3("position_m", ZERO3, minimum=-MAX_POSITION_M, maximum=MAX_POSITION_M)
    if position[2] > 0.0:
        raise s.error("position_m[2]", f"down {position[2]:g} m is below the ground: it must be "
                                       "<= 0 (the ground is at z = 0, NED)")
    attitude = s.vector3("attitude_deg", ZERO3, minimum=-180.0, maximum=180.0)
    if abs(attitude[1]) > 90.0:
        raise s.error("attitude_deg[1]", f"pitch must lie within -90..90 deg, got {attitude[1]:g}")
    out = InitialState(
        position_m=position,
        velocity_m_s=s.vector3("velocity_m_s", ZERO3, minimum=-1000.0, maximum=1000.0),
        attitude_rad=(attitude[0] * _DEG, attitude[1] * _DEG, attitude[2] * _DEG),
        rates_rad_s=s.vector3("rates_deg_s", ZERO3, minimum=-10000.0, maximum=10000.0,
                              scale=_DEG),
    )
    s.done()
    return out
