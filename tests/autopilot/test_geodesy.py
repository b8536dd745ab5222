"""Flat-earth local NED: one function for scalars (mission import) and arrays (logs)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.geodesy import WGS84_RADIUS_M, geodetic_to_local_ned

pytestmark = pytest.mark.unit


def test_distances_on_the_sphere():
    metres_per_degree = WGS84_RADIUS_M * math.pi / 180.0
    north, east, down = geodetic_to_local_ned(60.001, 10.002, 95.0, (60.0, 10.0, 100.0))
    assert north == pytest.approx(0.001 * metres_per_degree, rel=1e-9)
    assert east == pytest.approx(0.002 * metres_per_degree * 0.5, rel=1e-9)  # cos 60 deg
    assert down == 5.0
    assert geodetic_to_local_ned(60.0, 10.0, 100.0, (60.0, 10.0, 100.0)) == (0.0, 0.0, -0.0)


@settings(max_examples=100, deadline=None)
@given(lat0=st.floats(-85, 85), lon0=st.floats(-179, 179), alt0=st.floats(-100, 5000),
       seed=st.integers(0, 2**32 - 1))
def test_arrays_give_the_scalar_results(lat0, lon0, alt0, seed):
    rng = np.random.default_rng(seed)
    lat = lat0 + rng.uniform(-0.05, 0.05, 20)
    lon = lon0 + rng.uniform(-0.05, 0.05, 20)
    alt = alt0 + rng.uniform(-50, 50, 20)
    arrays = geodetic_to_local_ned(lat, lon, alt, (lat0, lon0, alt0))
    scalars = [geodetic_to_local_ned(float(a), float(b), float(c), (lat0, lon0, alt0))
               for a, b, c in zip(lat, lon, alt, strict=True)]
    assert all(type(v) is float for s in scalars for v in s)  # plain floats for YAML missions
    np.testing.assert_array_equal(np.column_stack(arrays), np.array(scalars))
