"""MAVProxy (the real client, 1.8.x) against the real plant + autopilot, over the TCP server.

MAVProxy runs as a subprocess whose interactive shell reads commands from a
pipe (``--non-interactive`` ignores stdin and ``--cmd`` runs before the link is
up), with its state in a temporary directory and no ``--out`` links.  A
pymavlink :class:`gcs_tools.vehicle.Vehicle` on a second link checks what the
vehicle really did.  Waits are bounded in wall time; MAVProxy is ended by PID.
"""
from __future__ import annotations

import math
import struct

import pytest

from gcs_tools.testing import sitl
from link.mavlink import mavutil

from .clientutil import MavProxy, free_tcp_port, mavproxy_exe

pytestmark = pytest.mark.skipif(mavproxy_exe() is None, reason="mavproxy.py (MAVProxy) is not installed")

AUTO_MODES = {33816576, 67371008}          # AUTO.TAKEOFF, AUTO.MISSION (PX4 layout)


def wpl(home) -> str:
    """A QGC WPL 110 file of three items a few metres from home, 4 m up (line 0 is item 0 here, PX4 style)."""
    lat, lon = home.lat_deg, home.lon_deg
    d = 5e-5                                  # about 5 m
    rows = [(0, 1, 3, 16, 0, 0, 0, 0, lat + d, lon, 4.0, 1),
            (1, 0, 3, 16, 0, 0, 0, 0, lat + d, lon + d, 4.0, 1),
            (2, 0, 3, 21, 0, 0, 0, 0, 0, 0, 0.0, 1)]
    return "QGC WPL 110\n" + "".join("\t".join(f"{x:.8f}" if isinstance(x, float) else str(x) for x in r) + "\n"
                                     for r in rows)


def test_mavproxy_params_mission_arm_and_mission_start(tmp_path):
    tcp = free_tcp_port()
    with sitl(speedup=10, seed=3, extra_args=["--tcp", str(tcp)]) as v:
        mp = MavProxy(f"tcp:127.0.0.1:{tcp}", tmp_path / "mavproxy")
        try:
            # connect: MAVProxy asks for @PARAM/param.pck over MAVLink FTP first; the NAK sends it to
            # the parameter protocol at once, so the whole table arrives within a few seconds
            mp.expect(r"Detected vehicle 1:1", 20, since_start=True)
            n = int(mp.expect(r"Received (\d+) parameters", 20, since_start=True).group(1))
            assert n == len(v.param_list())
            mp.cmd("param fetch")
            assert int(mp.expect(r"Received (\d+) parameters", 15).group(1)) == n
            mp.cmd("param show EST_TYPE")
            shown = float(mp.expect(r"EST_TYPE\s+(\S+)", 5).group(1))     # INT32 5, bytewise: MAVProxy shows
            assert shown != 5.0 and struct.unpack("<i", struct.pack("<f", shown))[0] == 5   # the float, 7e-45
            # param set (MAVProxy sends REAL32) -> the other ground station sees the change
            mp.cmd("param set FS_GCS_HOVER 3.5")
            v.wait_until(lambda v: v.param_get("FS_GCS_HOVER") == 3.5, timeout_sim_s=30, timeout_wall_s=10)
            # ... and so does MAVProxy, once its link thread has taken the vehicle's PARAM_VALUE echo
            assert float(mp.ask_until("param show FS_GCS_HOVER", r"FS_GCS_HOVER\s+(\S+)", 3.5).group(1)) == 3.5
            # an out-of-range set is refused: the value is unchanged and the vehicle says why
            mp.cmd("param set HDG_KP 11")
            mp.expect(r"rejected HDG_KP", 10)
            assert v.param_get("HDG_KP") != 11

            # wp load of a QGC WPL 110 file, then wp list
            home = v.home_or_request(5.0)
            path = tmp_path / "three.txt"
            path.write_text(wpl(home))
            mp.cmd(f"wp load {path}")
            mp.expect(r"Sent all 3 waypoints", 15)
            items = v.mission_download()
            assert [i.command for i in items] == [16, 16, 21]
            assert math.isclose(items[1].x, home.lat_deg + 5e-5, abs_tol=1e-7)
            assert math.isclose(items[1].z, 4.0, abs_tol=1e-3)
            mp.cmd("wp list")
            mp.expect(r"Saved 3 waypoints", 15)

            # arm throttle; long MISSION_START flies the mission (the layout-free way from MAVProxy)
            v.wait_armable(timeout_sim_s=60, timeout_wall_s=30)
            mp.cmd("arm throttle")
            v.wait_until(lambda v: v.armed, timeout_sim_s=10, timeout_wall_s=10, what="armed by MAVProxy")
            mp.cmd("long MISSION_START")
            mp.expect(r"COMMAND_ACK: MISSION_START: ACCEPTED", 10)
            v.wait_until(lambda v: v.custom_mode in AUTO_MODES, timeout_sim_s=10, timeout_wall_s=10,
                         what="AUTO.TAKEOFF / AUTO.MISSION after MISSION_START")
            v.wait_until(lambda v: (v.altitude_rel_m or 0) > 1.0, timeout_sim_s=40, timeout_wall_s=30,
                         what="climbing into the mission")
        finally:
            mp.close()
        assert mp.proc.poll() is not None
    # MAVProxy's own tlog has the FTP exchange: our NAK (opcode 129) to its first request
    tlog = next((tmp_path / "mavproxy").rglob("mav.tlog"))
    log = mavutil.mavlink_connection(str(tlog))
    naks = 0
    while (m := log.recv_match(type="FILE_TRANSFER_PROTOCOL")) is not None:
        if m.get_srcSystem() == 1 and m.payload[3] == 129:
            naks += 1
    assert naks >= 1


def test_mavproxy_sets_up_and_removes_signing_over_tcp(tmp_path):
    """``signing setup KEY`` sends SETUP_SIGNING on the TCP link: MAVProxy then talks signed, an unsigned
    ground station is refused (no --allow-unsigned), and ``signing remove`` (an all-zero key) turns it off."""
    from gcs_tools.errors import ParamError
    tcp = free_tcp_port()
    with sitl(speedup=5, seed=4, extra_args=["--tcp", str(tcp)]) as v:
        mp = MavProxy(f"tcp:127.0.0.1:{tcp}", tmp_path / "mavproxy",
                      modules="log,wp,param,arm,mode,cmdlong,misc,ftp,signing")
        try:
            mp.expect(r"Received (\d+) parameters", 20, since_start=True)
            mp.cmd("signing setup minirotor-test-key")
            mp.expect(r"signing enabled", 10)
            mp.cmd("param fetch")
            assert int(mp.expect(r"Received (\d+) parameters", 15).group(1)) > 0       # signed both ways
            with pytest.raises(ParamError):
                v.param_get("EST_TYPE", timeout_s=0.5, retries=2)                      # unsigned: dropped
            mp.cmd("signing remove")
            mp.expect(r"signing disabled", 10)
            assert v.param_get("EST_TYPE") == 5.0
        finally:
            mp.close()
