"""demo report-flight (against the fake vehicle) and the process handling of gcs_tools.testing."""
import math
import socket
import subprocess
import sys

import pytest

from gcs_fake_vehicle import FakeVehicle
from gcs_tools import demo, testing
from gcs_tools.errors import NoVehicle
from gcs_tools.mission import Home
from link.geo import geodetic_to_ned
from link.units import FT_M


def test_target_is_60_ft_south_8_ft_east_of_home():
    home = Home(34.7107, -86.7505, 210.0)
    t = demo.target_from_home(home)
    n, e, _ = geodetic_to_ned(t.lat_deg, t.lon_deg, t.alt_m, home.lat_deg, home.lon_deg, home.alt_m)
    assert n / FT_M == pytest.approx(-60.0, abs=1e-3) and e / FT_M == pytest.approx(8.0, abs=1e-3)


def test_commands_use_free_ports_and_lockstep(tmp_path):
    (cmd,) = testing.build_commands("udpout:127.0.0.1:40001", 40002, 25.0, tmp_path, seed=7, launcher="sitl",
                                    wind="3,270", home="34.7,-86.7,200,-142")
    assert cmd[:4] == [sys.executable, "-u", "-m", "link.cli"] and cmd[4] == "sitl"
    args = " ".join(cmd)
    for part in ("--gcs udpout:127.0.0.1:40001", "--plant-port 40002", "--speedup 25", "--tcp 0", "--seed 7",
                 "--wind 3,270", "--home 34.7,-86.7,200,-142", f"--workdir {tmp_path}"):
        assert part in args
    assert "--free-running" not in args
    plant, ap = testing.build_commands("udpout:127.0.0.1:40001", 40002, 0, tmp_path, launcher="split")
    assert plant[3] == "plant" and ap[3] == "autopilot" and "--no-default-links" in ap
    with pytest.raises(ValueError):
        testing.build_commands("u", 1, 1, tmp_path, launcher="nope")


CHILD = ("import signal, sys, time\n"
         "signal.signal(signal.SIGTERM, signal.SIG_IGN)\n"
         "print('ready', flush=True)\n"
         "time.sleep(60)\n")
PARENT = ("import subprocess, sys, time\n"
          f"p = subprocess.Popen([sys.executable, '-c', {CHILD!r}], stdout=subprocess.PIPE, text=True)\n"
          "p.stdout.readline()\n"
          "print(p.pid, flush=True)\n"
          "time.sleep(60)\n")


def test_stop_ends_the_whole_family_by_pid():
    parent = subprocess.Popen([sys.executable, "-c", PARENT], stdout=subprocess.PIPE, text=True)
    run = testing.SitlProcesses(procs=[parent])
    try:
        child_pid = int(parent.stdout.readline())
        assert [pid for pid, _ in testing.descendants(parent.pid)] == [child_pid]
        assert testing._is_running(child_pid)
    finally:
        run.stop(term_wait_s=0.5, kill_wait_s=1.0)
        parent.stdout.close()
    assert parent.returncode is not None
    assert not testing._is_running(child_pid)


def test_sitl_start_failure_is_reported_with_its_output():
    with pytest.raises(NoVehicle, match="exited during start-up") as e:
        with testing.sitl(speedup=10, extra_args=["--no-such-option"], start_timeout_s=20):
            pass
    assert "no-such-option" in str(e.value)


def test_report_flight_against_the_fake(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    lines = []
    with FakeVehicle(speedup=20.0, send_to=("127.0.0.1", port)):
        summary = demo.report_flight(tmp_path, hover_s=5.0, connect=f"udpin:127.0.0.1:{port}", log=lines.append)
    for name in ("fig21_altitude.png", "fig22_speed.png", "fig23_orientation.png", "fig24_trajectory.png",
                 "fig_attitude_truth.png", "summary.json", "summary.txt", "report-flight.tlog"):
        assert (tmp_path / name).exists(), name
    t0, t1 = summary["phases"]["hover_window_s"]
    assert t1 - t0 >= 5.0
    assert summary["horizontal_error_p95_ft"] < 1.0          # the fake jumps onto the target
    assert summary["altitude_min_ft"] == pytest.approx(30.0, abs=1.0)
    assert any("landed" in ln for ln in lines)
    assert math.isfinite(summary["attitude_rms_error_deg"]["roll"])


def test_demo_cli_help_and_errors(capsys, tmp_path):
    assert demo.main(["report-flight", "--help"]) == 0
    assert "report" in capsys.readouterr().out
    assert demo.main([]) == 2
    with FakeVehicle(silent=True) as fake:
        rc = demo.main(["report-flight", "--out", str(tmp_path), "--connect", fake.url, "--start-timeout", "0.2"])
    assert rc == 3 and "no HEARTBEAT" in capsys.readouterr().err


def test_sitl_yields_a_connected_vehicle_and_ends_every_process():
    with testing.sitl(speedup=10, start_timeout_s=30) as v:
        pids = [p.pid for p in v.processes.procs]
        family = [pid for p in pids for pid, _ in testing.descendants(p)]
        assert len(family) >= 2                       # minirotor sitl's plant and autopilot
        assert v.target_system == 1 and v.mode is not None
        v.wait_sim_s(1.0)
        assert v.attitude is not None
        workdir = v.processes.workdir
    for pid in pids + family:
        assert not testing._is_running(pid)
    assert not workdir.exists()
