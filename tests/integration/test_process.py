"""The real plant and autopilot processes on 127.0.0.1, driven as a ground station would.

Every test starts its own processes on free ports (gcs_tools.testing.sitl) and
ends them by PID; waits are bounded in simulated and in wall time.
"""
import os
import signal
import subprocess
import sys
import time

import pytest

from gcs_tools.testing import free_udp_port, sitl
from link.mavlink import mavlink, mavutil


def test_identity_and_default_streams():
    with sitl(speedup=0, seed=2) as v:
        hb = v.latest("HEARTBEAT")
        assert hb.type == mavlink.MAV_TYPE_HELICOPTER
        assert hb.autopilot == mavlink.MAV_AUTOPILOT_GENERIC
        assert hb.get_srcComponent() == 1
        assert hb.get_msgbuf()[0] == 0xFD                      # MAVLink 2 from the first packet
        v.wait_until(lambda v: v.sim_time_s is not None, timeout_sim_s=5, timeout_wall_s=10)
        # before the first fix there is no position at all (issue 9 item 7), then it streams
        v.wait_until(lambda v: v.latest("HOME_POSITION") is not None, timeout_sim_s=30, timeout_wall_s=60)
        gpi = v.latest("GLOBAL_POSITION_INT")
        assert gpi is None or (gpi.lat, gpi.lon) != (0, 0)
        t0 = v.sim_time_s
        before = v.message_counts
        v.wait_sim_s(4.0, timeout_wall_s=30)
        dt = v.sim_time_s - t0
        after = v.message_counts
        rate = {k: (after.get(k, 0) - before.get(k, 0)) / dt for k in after}
        assert rate["ATTITUDE"] >= 12 * 0.9
        assert rate["ATTITUDE_QUATERNION"] >= 12 * 0.9
        assert rate["GLOBAL_POSITION_INT"] >= 4 * 0.9
        assert rate["LOCAL_POSITION_NED"] >= 4 * 0.9
        for name in ("SYS_STATUS", "GPS_RAW_INT", "VFR_HUD", "BATTERY_STATUS", "EXTENDED_SYS_STATE",
                     "HOME_POSITION", "SERVO_OUTPUT_RAW", "SCALED_IMU", "SCALED_PRESSURE", "SIM_STATE",
                     "CURRENT_MODE", "MISSION_CURRENT"):
            assert rate.get(name, 0) > 0, name
        # the autopilot's clock is the plant's: simulated time runs well ahead of the wall clock
        assert v.sim_time_s > 2.0


def test_pre_arm_state_reaches_the_ground_station():
    with sitl(speedup=0, seed=4) as v:
        v.wait_armable(timeout_sim_s=30, timeout_wall_s=30)
        assert v.prearm_ok
        v.arm()
        assert v.armed
        v.disarm()
        v.wait_until(lambda v: v.armed is False, timeout_sim_s=5, timeout_wall_s=10)


def test_plant_killed_mid_flight_is_reported_and_nothing_hangs():
    with sitl(speedup=0, seed=5, launcher="split") as v:
        v.wait_armable(timeout_sim_s=30, timeout_wall_s=30)
        v.arm()
        v.takeoff(5.0)
        v.wait_until(lambda v: (v.altitude_rel_m or 0) > 1.0, timeout_sim_s=40, timeout_wall_s=60)
        plant, autopilot = v.processes.procs
        plant.send_signal(signal.SIGKILL)
        plant.wait(5)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and not any("plant link lost" in s.text for s in v.statustexts):
            v.wait_for_update(0.2)
        assert any("plant link lost" in s.text for s in v.statustexts)
        # the autopilot keeps its ground link: heartbeats go on and commands are answered
        n = v.message_counts.get("HEARTBEAT", 0)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and v.message_counts.get("HEARTBEAT", 0) < n + 2:
            v.wait_for_update(0.2)
        assert v.message_counts.get("HEARTBEAT", 0) >= n + 2
        assert v.param_get("EST_TYPE") == 5
        assert autopilot.poll() is None


def test_port_in_use_is_one_clear_line(tmp_path):
    import socket
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    try:
        r = subprocess.run([sys.executable, "-m", "autopilot", "--no-default-links", "--tcp", "0",
                            "--plant-port", str(free_udp_port()), "--gcs", f"udpin:127.0.0.1:{port}",
                            "--workdir", str(tmp_path)], capture_output=True, text=True, timeout=30)
    finally:
        s.close()
    assert r.returncode == 2
    assert str(port) in r.stderr and "--instance" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("prog", [["link.cli", "sitl"], ["plant"], ["autopilot"]])
@pytest.mark.parametrize("port", ["0", "65536", "x"])
def test_a_plant_port_outside_1_to_65535_is_refused_before_anything_starts(prog, port, tmp_path):
    """Port 0 used to bind an ephemeral port that the autopilot was never told: the SITL waited for ever."""
    r = subprocess.run([sys.executable, "-m", *prog, "--plant-port", port], capture_output=True, text=True,
                       timeout=30, cwd=tmp_path, env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)))
    assert r.returncode == 2
    assert "--plant-port" in r.stderr and "Traceback" not in r.stderr


def test_every_link_is_logged_to_a_tlog_that_pymavlink_reads():
    with sitl(speedup=0, seed=6, keep_workdir=True) as v:
        v.param_get("EST_TYPE")                     # a request in, a reply out
        v.wait_sim_s(2.0, timeout_wall_s=20)
        workdir = v.processes.workdir
    try:
        logs = sorted((workdir / "logs").glob("*.tlog"))
        assert len(logs) == 1
        log = mavutil.mavlink_connection(str(logs[0]))
        seen = set()
        while True:
            m = log.recv_match()
            if m is None:
                break
            seen.add(m.get_type())
        assert {"HEARTBEAT", "ATTITUDE", "PARAM_VALUE"} <= seen      # what the vehicle sent
        assert "PARAM_REQUEST_READ" in seen                        # what the ground station sent
    finally:
        import shutil
        shutil.rmtree(workdir, ignore_errors=True)
