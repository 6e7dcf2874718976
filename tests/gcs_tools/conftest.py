"""Fixtures of the ground-station tests: a fake vehicle on a free 127.0.0.1 port and a Vehicle connected to it."""
from __future__ import annotations

import threading

import pytest

from gcs_fake_vehicle import FakeVehicle
from gcs_tools.vehicle import Vehicle


@pytest.fixture
def fake():
    with FakeVehicle(speedup=10.0) as fv:
        yield fv


@pytest.fixture
def vehicle(fake):
    with Vehicle.connect(fake.url, timeout_s=5.0) as v:
        yield v


@pytest.fixture(autouse=True)
def _no_threads_left():
    before = {t.ident for t in threading.enumerate()}
    yield
    left = [t for t in threading.enumerate() if t.ident not in before and t.name.startswith(("gcs-reader", "fake-"))]
    assert not left, f"threads left running: {left}"


def write_synthetic_tlog(path, duration_s: float = 100.0, radius_m: float = 2.0, roll_bias_deg: float = 0.5,
                         truth: bool = True):
    """A hover tlog written with pymavlink: the truth circles the target at ``radius_m``
    at 30 ft, the estimate has a constant roll bias.  Returns (home, target)."""
    import math
    import struct

    from link.geo import ned_to_geodetic
    from link.mavlink import mavlink, new_codec
    from link.units import FT_M, deg_to_e7, m_to_mm
    from gcs_tools.mission import Home

    home = Home(34.7107, -86.7505, 210.0)
    tlat, tlon, _ = ned_to_geodetic(-60 * FT_M, 8 * FT_M, 0.0, home.lat_deg, home.lon_deg, home.alt_m)
    target = Home(tlat, tlon, home.alt_m)
    codec = new_codec(1, 1)
    gcs = new_codec(255, 190)
    alt = 30 * FT_M
    with open(path, "wb") as f:
        def put(msg, t_s, c=codec):
            f.write(struct.pack(">Q", int(1.7e15 + t_s * 1e6)) + msg.pack(c))
        put(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3), 0.0, gcs)
        put(mavlink.MAVLink_heartbeat_message(4, 0, 0, 3 << 16, 4, 3), 0.0)
        put(mavlink.MAVLink_home_position_message(deg_to_e7(home.lat_deg), deg_to_e7(home.lon_deg),
                                                  m_to_mm(home.alt_m), 0, 0, 0, [1, 0, 0, 0], 0, 0, 0), 0.0)
        n = int(duration_s * 12)
        for k in range(n):
            t = k / 12.0
            ms = int(round(t * 1000))
            a = 2 * math.pi * t / 20.0
            north, east = -60 * FT_M + radius_m * math.cos(a), 8 * FT_M + radius_m * math.sin(a)
            h = alt + 0.3 * math.sin(2 * math.pi * t / 7.0)
            lat, lon, amsl = ned_to_geodetic(north, east, -h, home.lat_deg, home.lon_deg, home.alt_m)
            roll, pitch, yaw = math.radians(2 * math.sin(t)), math.radians(-1.0), math.radians(-142.0)
            put(mavlink.MAVLink_attitude_message(ms, roll + math.radians(roll_bias_deg), pitch, yaw, 0, 0, 0), t)
            cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
            if truth:
                put(mavlink.MAVLink_sim_state_message(cy, 0, 0, sy, roll, pitch, yaw, 0, 0, -9.8, 0, 0, 0, lat, lon, amsl,
                                                      0, 0, 0.5, 0.2, 0.0, deg_to_e7(lat), deg_to_e7(lon)), t)
            if k % 3 == 0:
                put(mavlink.MAVLink_global_position_int_message(ms, deg_to_e7(lat), deg_to_e7(lon), m_to_mm(amsl),
                                                                m_to_mm(h), 50, 20, 0, 21800), t)
                put(mavlink.MAVLink_named_value_float_message(ms, b"alt_ref", alt), t)
                put(mavlink.MAVLink_named_value_float_message(ms, b"phi_true", 0.0), t)
                put(mavlink.MAVLink_named_value_float_message(ms, b"psi_ref", yaw), t)
            if k % 12 == 0:
                put(mavlink.MAVLink_heartbeat_message(4, 0, 128, 3 << 16, 4, 3), t)
    return home, target


@pytest.fixture(scope="module")
def synthetic_tlog(tmp_path_factory):
    """Written once per module (about a second): the tests only read it."""
    path = tmp_path_factory.mktemp("synthetic") / "hover.tlog"
    home, target = write_synthetic_tlog(path)
    return path, home, target


@pytest.fixture
def tlog_writer():
    """``write_synthetic_tlog`` itself, for tests that need other arguments."""
    return write_synthetic_tlog
