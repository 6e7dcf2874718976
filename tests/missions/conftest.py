"""Scripted missions against the real plant and autopilot processes (lockstep, as fast as the machine allows)."""
import math
from contextlib import contextmanager

import pytest

from gcs_tools.testing import sitl
from link import geo

CRUISE_ALT_M = 9.144          # 30 ft, the report's hover height
# the script paces the simulator (gcs_tools.testing.sitl's lockstep_s): on a loaded machine the reader cannot fall
# behind the telemetry, and a seed flies the same flight at any load. 0.1 s keeps a stream sent once a step
# (test_manual_offboard) inside the vehicle's 0.5 s offboard timeout.
LOCKSTEP_S = 0.1


def ned_of(v, lat_deg, lon_deg, alt_m):
    """A point in local NED about the vehicle's home (m)."""
    h = v.home_or_request()
    return geo.geodetic_to_ned(lat_deg, lon_deg, alt_m, h.lat_deg, h.lon_deg, h.alt_m)


def point(v, north_m, east_m):
    """(lat, lon) of a point north_m / east_m of home."""
    h = v.home_or_request()
    lat, lon, _ = geo.ned_to_geodetic(north_m, east_m, 0.0, h.lat_deg, h.lon_deg, h.alt_m)
    return lat, lon


def truth_ne(v):
    """The true position (forwarded SIM_STATE) north/east of home, m."""
    t = v.truth
    n, e, _ = ned_of(v, t.lat_deg, t.lon_deg, t.alt_m)
    return n, e


def truth_distance(v, north_m, east_m):
    n, e = truth_ne(v)
    return math.hypot(n - north_m, e - east_m)


@contextmanager
def hovering(**sitl_kw):
    """A vehicle armed and hovering at 30 ft above home."""
    with sitl(speedup=0, lockstep_s=LOCKSTEP_S, **sitl_kw) as v:
        v.wait_armable(timeout_sim_s=60)
        v.arm()
        v.takeoff(CRUISE_ALT_M)
        v.wait_altitude(CRUISE_ALT_M, tol_m=0.6, timeout_sim_s=60)
        v.wait_mode("AUTO.LOITER", timeout_sim_s=10)
        yield v


@pytest.fixture
def airborne():
    """Hovering at 30 ft in calm air with the typical sensors."""
    with hovering(seed=11) as v:
        yield v
