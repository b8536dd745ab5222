"""Geodetic positions as local north-east-down metres about an origin fix.

Mission imports (waypoint latitudes and longitudes) and flight logs (DataFlash POS) both need
positions in the local NED frame the controller flies in. Both use one flat-earth
(equirectangular) projection about the origin: north is the latitude difference times the
earth radius, east the longitude difference times the radius of the origin's parallel, on a
sphere of the WGS-84 equatorial radius. Its error grows with the distance from the origin (the
earth's curvature and flattening, under about 1 % of the offset), fine over a flight's few
kilometres.
"""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np

WGS84_RADIUS_M = 6_378_137.0  # WGS-84 semi-major axis (equatorial radius)
_RAD_PER_DEG = math.pi / 180.0  # the factor math.radians and np.radians apply

Coordinate = TypeVar("Coordinate", float, np.ndarray)


def geodetic_to_local_ned(lat_deg: Coordinate, lon_deg: Coordinate, alt_m: Coordinate,
                          origin: tuple[float, float, float]
                          ) -> tuple[Coordinate, Coordinate, Coordinate]:
    """Flat-earth local NED of geodetic positions about an origin.

    Parameters
    ----------
    lat_deg, lon_deg : float or ndarray
        Latitude and longitude [deg].
    alt_m : float or ndarray
        Altitude [m], in the same datum as the origin's altitude.
    origin : (float, float, float)
        Latitude [deg], longitude [deg] and altitude [m] of the local frame's origin (pass
        altitude 0 for altitudes already relative to it).

    Returns
    -------
    north, east, down : float or ndarray
        Local NED [m], floats for float input and arrays for array input.
    """
    lat0, lon0, alt0 = origin
    # differences first, in degrees: exact for nearby fixes, so only the scaling rounds
    north = (lat_deg - lat0) * _RAD_PER_DEG * WGS84_RADIUS_M
    east = (lon_deg - lon0) * _RAD_PER_DEG * WGS84_RADIUS_M * math.cos(lat0 * _RAD_PER_DEG)
    return north, east, -(alt_m - alt0)
