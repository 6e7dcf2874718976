"""Issue 14's table, row by row, against the real plant + autopilot: ArduPilot-style clients.

pymavlink as DroneKit drives it (NAV_TAKEOFF param7 above home, SET_MODE with
ArduCopter numbers, RC_CHANNELS_OVERRIDE sticks) through :class:`gcs_tools.Vehicle`,
and MAVProxy (a subprocess on the TCP server) with ``mode GUIDED`` / ``takeoff`` /
``wp load`` / ``mode AUTO`` / ``param show``.  Lockstep, as fast as the machine goes.
"""
from __future__ import annotations

import struct

import pytest

from gcs_tools.testing import sitl
from link.mavlink import mavlink as M

from .clientutil import MavProxy, free_tcp_port, mavproxy_exe

ALTCTL, AUTO_LOITER, AUTO_RTL, AUTO_LAND = 2 << 16, 4 << 16 | 3 << 24, 4 << 16 | 5 << 24, 4 << 16 | 6 << 24
AUTO_TAKEOFF, AUTO_MISSION = 4 << 16 | 2 << 24, 4 << 16 | 4 << 24


def override(v, ch3: int) -> None:
    """RC_CHANNELS_OVERRIDE as DroneKit's ``vehicle.channels.overrides`` sends it: 1-4 set, the rest released."""
    v.send(M.MAVLink_rc_channels_override_message(1, 1, 1500, 1500, ch3, 1500, 0, 0, 0, 0))


def test_pymavlink_takeoff_above_home_then_alt_hold_by_rc_override():
    with sitl(speedup=0, seed=5) as v:
        v.wait_armable(timeout_sim_s=60)
        v.arm()
        # row 1: NAV_TAKEOFF param7 = 10, metres above home as ArduPilot reads it (params 1-6 zero)
        ack = v.command_long(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10.0)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        v.wait_until(lambda v: v.custom_mode == AUTO_LOITER, timeout_sim_s=60, what="takeoff complete, holding")
        v.wait_until(lambda v: v.sim_time_s is not None, 5)
        t_end = v.sim_time_s + 3.0
        alts = []
        v.wait_until(lambda v: alts.append(v.altitude_rel_m) or v.sim_time_s > t_end, timeout_sim_s=10)
        alts = [a for a in alts if a is not None]
        assert alts and all(9.0 < a < 11.0 for a in alts), (min(alts), max(alts))
        # row 4: ALT_HOLD by its ArduCopter number, then the throttle stick up on channel 3
        v.send(M.MAVLink_set_mode_message(1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 2))
        v.wait_until(lambda v: v.custom_mode == ALTCTL, timeout_sim_s=5, what="ALTCTL from ArduCopter ALT_HOLD (2)")
        a0, t0 = v.altitude_rel_m, v.sim_time_s
        override(v, 1850)
        v.wait_until(lambda v: v.sim_time_s > t0 + 2.0, timeout_sim_s=5)
        override(v, 1850)                                    # a second one keeps it live past RC_OVERRIDE_TIME
        v.wait_until(lambda v: v.sim_time_s > t0 + 4.0, timeout_sim_s=5)
        climb = v.altitude_rel_m - a0
        assert climb > 3.0, climb                            # 1.4 m/s commanded; it was 0.2 m (override ignored)
        # the override lapses RC_OVERRIDE_TIME (3 s) after the last one: sticks centre, the altitude holds;
        # FS_RC_TIME (2 s) later the RC failsafe returns to launch
        t_last = t0 + 2.0
        v.wait_until(lambda v: any("lapsed" in s.text for s in v.statustexts), timeout_sim_s=6, what="lapse")
        assert v.custom_mode == ALTCTL
        v.wait_until(lambda v: v.custom_mode == AUTO_RTL, timeout_sim_s=8, what="RC failsafe RTL")
        assert v.sim_time_s >= t_last + 3.0 + 2.0 - 0.5
        assert any("RC failsafe" in s.text for s in v.statustexts)


def wpl(home) -> str:
    """Two items (QGC WPL 110, line 0 = item 0 here): waypoints 5 m north at 4 m and 5 m east of it."""
    lat, lon, d = home.lat_deg, home.lon_deg, 5e-5
    rows = [(0, 1, 3, 16, 0, 0, 0, 0, lat + d, lon, 4.0, 1), (1, 0, 3, 16, 0, 0, 0, 0, lat + d, lon + d, 4.0, 1)]
    return "QGC WPL 110\n" + "".join("\t".join(f"{x:.8f}" if isinstance(x, float) else str(x) for x in r) + "\n"
                                     for r in rows)


needs_mavproxy = pytest.mark.skipif(mavproxy_exe() is None, reason="mavproxy.py (MAVProxy) is not installed")


@needs_mavproxy
def test_mavproxy_wp_load_arm_mode_auto_flies_the_mission(tmp_path):
    """Row 3: ``wp load`` of a 2-item mission, ``arm throttle``, ``mode AUTO``: it takes off and flies it."""
    tcp = free_tcp_port()
    with sitl(speedup=0, seed=3, extra_args=["--tcp", str(tcp)]) as v:
        mp = MavProxy(f"tcp:127.0.0.1:{tcp}", tmp_path / "mavproxy")
        try:
            mp.expect(r"Received (\d+) parameters", 30, since_start=True)
            home = v.home_or_request(5.0)
            path = tmp_path / "two.txt"
            path.write_text(wpl(home))
            mp.cmd(f"wp load {path}")
            mp.expect(r"Sent all 2 waypoints", 15)
            v.wait_armable(timeout_sim_s=60, timeout_wall_s=30)
            mp.cmd("arm throttle")
            v.wait_until(lambda v: v.armed, timeout_sim_s=30, timeout_wall_s=15, what="armed by MAVProxy")
            mp.cmd("mode AUTO")
            mp.expect(r"COMMAND_ACK: DO_SET_MODE: ACCEPTED", 10)
            v.wait_until(lambda v: v.custom_mode in (AUTO_TAKEOFF, AUTO_MISSION), timeout_sim_s=10,
                         timeout_wall_s=10, what="AUTO from MAVProxy's mode AUTO")
            v.wait_until(lambda v: v.custom_mode == AUTO_MISSION and 0 in v.mission_reached_all, timeout_sim_s=90,
                         timeout_wall_s=90, what="the first waypoint reached")
        finally:
            mp.close()
        assert mp.proc.poll() is not None


@needs_mavproxy
def test_mavproxy_guided_takeoff_rtl_and_integer_params(tmp_path):
    """Row 2: ``mode GUIDED``, ``arm throttle``, ``takeoff 8`` climbs to 8 m and holds; ``param show/set``;
    ``mode ALT_HOLD`` with ``rc 3 1850`` climbs; ``mode RTL``."""
    tcp = free_tcp_port()
    with sitl(speedup=0, seed=4, extra_args=["--tcp", str(tcp)]) as v:
        mp = MavProxy(f"tcp:127.0.0.1:{tcp}", tmp_path / "mavproxy")
        try:
            mp.expect(r"Received (\d+) parameters", 30, since_start=True)
            # integer parameters: MAVProxy shows the INT32 bytes as a float (it decodes bytewise only for
            # MAV_AUTOPILOT_PX4); its REAL32 `param set` is read as a C-cast and the vehicle takes it
            mp.cmd("param show EST_TYPE")
            shown = float(mp.expect(r"EST_TYPE\s+(\S+)", 5).group(1))
            assert struct.unpack("<i", struct.pack("<f", shown))[0] == 5
            mp.cmd("param set FS_GCS_ACT 2")
            v.wait_until(lambda v: v.param_get("FS_GCS_ACT") == 2.0, timeout_sim_s=30, timeout_wall_s=10)
            mp.cmd("param set FS_GCS_ACT 1")
            v.wait_until(lambda v: v.param_get("FS_GCS_ACT") == 1.0, timeout_sim_s=30, timeout_wall_s=10)

            mp.cmd("mode GUIDED")
            v.wait_until(lambda v: v.custom_mode == AUTO_LOITER, timeout_sim_s=10, timeout_wall_s=10,
                         what="GUIDED = AUTO.LOITER")
            v.wait_armable(timeout_sim_s=60, timeout_wall_s=30)
            mp.cmd("arm throttle")
            v.wait_until(lambda v: v.armed, timeout_sim_s=30, timeout_wall_s=15, what="armed by MAVProxy")
            mp.cmd("takeoff 8")
            mp.expect(r"COMMAND_ACK: NAV_TAKEOFF: ACCEPTED", 10)
            v.wait_until(lambda v: (v.altitude_rel_m or 0) > 7.5, timeout_sim_s=60, timeout_wall_s=60,
                         what="climb to 8 m")
            v.wait_until(lambda v: v.custom_mode == AUTO_LOITER, timeout_sim_s=20, timeout_wall_s=20)
            assert (v.altitude_rel_m or 0) < 9.0
            # MAVProxy's sticks: `rc 3 1850` (RC_CHANNELS_OVERRIDE at 10 Hz, the other channels released)
            mp.cmd("mode ALT_HOLD")
            v.wait_until(lambda v: v.custom_mode == ALTCTL, timeout_sim_s=10, timeout_wall_s=10, what="ALT_HOLD")
            mp.cmd("module load rc")
            mp.cmd("rc 3 1850")
            a0, t0 = v.altitude_rel_m, v.sim_time_s
            v.wait_until(lambda v: v.sim_time_s > t0 + 3.0, timeout_sim_s=10, timeout_wall_s=20)
            assert v.altitude_rel_m - a0 > 2.0, v.altitude_rel_m - a0
            mp.cmd("mode RTL")
            v.wait_until(lambda v: v.custom_mode == AUTO_RTL, timeout_sim_s=10, timeout_wall_s=10, what="RTL")
            # the limit documented in docs/mavlink.md: MAVProxy compared the INT32 echo with its float and
            # gave up on a set that the vehicle had taken
            mp.expect(r"Failed to set FS_GCS_ACT", 10, since_start=True)
        finally:
            mp.close()
        assert mp.proc.poll() is not None
