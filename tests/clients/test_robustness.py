"""Robustness of the real autopilot process: garbage, vanishing and lossy ground stations, kill -9, GCS loss.

Every test starts its own processes on free 127.0.0.1 ports and ends them by
PID; waits are bounded in wall (and where it matters simulated) time.
"""
from __future__ import annotations

import json
import math
import os
import random
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from autopilot.services.base import f32
from gcs_tools.errors import MissionError
from gcs_tools.mission import MissionItem
from gcs_tools.testing import free_udp_port, sitl
from link.mavlink import mavlink as M, new_codec

from .clientutil import RawGcs, UdpRelay, end_process, free_tcp_port, mission_items_int


# ---- garbage -------------------------------------------------------------------------------------

def valid_frames() -> list[bytes]:
    """Well-formed, harmless frames from a ground station (system 250) to mutate."""
    c = new_codec(250, 190)
    msgs = [M.MAVLink_param_request_read_message(1, 1, b"EST_TYPE", -1),
            M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3),
            M.MAVLink_ping_message(123, 7, 0, 0),
            M.MAVLink_mission_request_list_message(1, 1, 0),
            M.MAVLink_command_long_message(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0),
            M.MAVLink_timesync_message(0, 42)]
    return [m.pack(c) for m in msgs]


def garbage(rng: random.Random, n: int) -> list[bytes]:
    """``n`` malformed datagrams: random bytes, truncated frames, bad CRCs, flipped bits, bad lengths, v1/v2 magic."""
    frames = valid_frames()
    out = []
    for i in range(n):
        f = bytearray(rng.choice(frames))
        k = i % 8
        if k == 0:
            d = bytes(rng.getrandbits(8) for _ in range(rng.randrange(0, 300)))
        elif k == 1:
            d = bytes(f[:rng.randrange(1, len(f))])                          # truncated
        elif k == 2:
            f[-1 - rng.randrange(2)] ^= 1 + rng.randrange(255)               # mis-CRC'd
            d = bytes(f)
        elif k == 3:
            f[rng.randrange(1, len(f) - 2)] ^= 1 << rng.randrange(8)         # a flipped bit in header/payload
            d = bytes(f)
        elif k == 4:
            f[1] = rng.randrange(256)                                        # wrong length field
            d = bytes(f)
        elif k == 5:
            d = b"\xfd" + bytes(rng.getrandbits(8) for _ in range(rng.randrange(0, 40)))
        elif k == 6:
            d = b"\xfe" + bytes(rng.getrandbits(8) for _ in range(rng.randrange(0, 40)))
        else:
            d = b"".join(bytes(rng.choice(frames))[:rng.randrange(1, 20)] for _ in range(rng.randrange(1, 30)))
        out.append(d)
    return out


def rates(v, sim_s: float, wall_s: float) -> dict[str, float]:
    """Messages per simulated second over the next ``sim_s`` of simulated time."""
    v.wait_until(lambda v: v.sim_time_s is not None, timeout_sim_s=5, timeout_wall_s=10)
    # no GLOBAL_POSITION_INT before the first fix (issue 9 item 7): rates from then on
    v.wait_until(lambda v: v.latest("GLOBAL_POSITION_INT") is not None, timeout_sim_s=10, timeout_wall_s=20)
    t0, c0 = v.sim_time_s, v.message_counts
    v.wait_sim_s(sim_s, timeout_wall_s=wall_s)
    dt, c1 = v.sim_time_s - t0, v.message_counts
    return {k: (c1.get(k, 0) - c0.get(k, 0)) / dt for k in c1}


def test_garbage_at_every_endpoint_is_ignored_and_the_loops_keep_schedule(tmp_path):
    tcp, inp = free_tcp_port(), free_udp_port()
    wd = tmp_path / "wd"
    with sitl(speedup=4, seed=7, workdir=wd, extra_args=["--tcp", str(tcp), "--gcs", f"udpin:127.0.0.1:{inp}"]) as v:
        # GLOBAL_POSITION_INT streams from the first fix on (issue 9 item 7): measure from there
        v.wait_until(lambda v: v.latest("HOME_POSITION") is not None, timeout_sim_s=30, timeout_wall_s=60)
        before = rates(v, 2.0, 10)
        out_link = next(iter(v._conn.clients))   # the autopilot's udpout socket (its source address)
        targets = [("127.0.0.1", inp), out_link]
        rng = random.Random(1234)
        junk = garbage(rng, 4000)
        tcp_sock = socket.create_connection(("127.0.0.1", tcp), timeout=5)
        udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        t0, c0 = v.sim_time_s, v.message_counts
        for i, d in enumerate(junk):
            udp.sendto(d, targets[i % 2])
            if i % 4 == 0:
                tcp_sock.sendall(d)
            if i % 200 == 0:
                v.wait_sim_s(0.05, timeout_wall_s=5)     # spread over some simulated time
        v.wait_sim_s(1.0, timeout_wall_s=10)
        during = {k: (v.message_counts.get(k, 0) - c0.get(k, 0)) / (v.sim_time_s - t0) for k in c0}
        # still answering on every endpoint
        assert v.param_get("EST_TYPE") == 5
        tcp_sock.sendall(bytes(300))             # let the stream parser finish whatever frame it was in
        tcp_sock.sendall(M.MAVLink_param_request_read_message(1, 1, b"FS_GCS_TO", -1).pack(new_codec(251, 190)))
        assert wait_tcp_param(tcp_sock, b"FS_GCS_TO", 5.0)
        g = RawGcs(f"udpout:127.0.0.1:{inp}", system_id=252)
        g.mav.send(M.MAVLink_param_request_read_message(1, 1, b"FS_GCS_TO", -1))
        assert g.recv("PARAM_VALUE", 5.0, lambda m: m.param_id == "FS_GCS_TO") is not None
        g.close()
        after = rates(v, 2.0, 10)
        # counted: SYS_STATUS.errors_comm carries the malformed input seen on all links (saturating)
        errors = v.latest("SYS_STATUS").errors_comm
        assert errors >= 2000, errors
        tcp_sock.close()
        udp.close()
        assert v.processes.alive()
    # streams kept their schedule in simulated time before, during and after the flood
    for r in (before, during, after):
        assert r.get("ATTITUDE", 0) >= 12 * 0.9, r
        assert r.get("GLOBAL_POSITION_INT", 0) >= 4 * 0.85, r
    # the process's own summary on exit: no missed deadlines (slips); overruns are wall-time compute
    log = (wd / "sitl.log").read_text(errors="replace")
    m = re.search(r"scheduler slips (\d+), overruns (\d+)", log)
    if m is not None:
        assert int(m.group(1)) == 0, m.group(0)


def wait_tcp_param(sock: socket.socket, name: bytes, timeout_s: float) -> bool:
    """True when a PARAM_VALUE for ``name`` arrives on the TCP stream within ``timeout_s``."""
    c = new_codec(251, 190)
    sock.settimeout(0.2)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            data = sock.recv(65536)
        except socket.timeout:
            continue
        for m in c.parse_buffer(data) or []:
            if m.get_type() == "PARAM_VALUE" and m.param_id.encode() == name:
                return True
    return False


# ---- a ground station that vanishes mid-upload ------------------------------------------------------

def test_gcs_vanishing_mid_upload_times_out_cleanly_and_the_next_upload_works():
    gport = free_udp_port()
    with sitl(speedup=2, seed=8, extra_args=["--gcs", f"udpout:127.0.0.1:{gport}"]) as v:
        old = [MissionItem(16, x=34.7107 + 1e-5 * i, y=-86.7505, z=4.0) for i in range(3)]
        v.mission_upload(old)
        g = RawGcs(f"udpin:127.0.0.1:{gport}")
        g.wait_vehicle()
        items = mission_items_int(8)
        g.mav.send(M.MAVLink_mission_count_message(1, 1, 8, 0))
        for seq in range(3):                                  # answer three requests, then vanish
            r = g.recv(("MISSION_REQUEST_INT", "MISSION_REQUEST"), 3.0, lambda m: m.seq == seq)
            assert r is not None, seq
            g.mav.send(items[seq])
        # meanwhile: the old mission is still the mission, and a second GCS cannot start an upload
        assert len(v.mission_download()) == 3
        with pytest.raises(MissionError) as e:
            v.mission_upload(old[:1])
        assert "DENIED" in str(e.value)
        t0 = time.monotonic()
        retries, ack, text = 0, None, None
        while time.monotonic() - t0 < 10.0 and (ack is None or text is None):
            m = g.recv(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK", "STATUSTEXT"), 0.5)
            if m is None:
                continue
            if m.get_type() == "MISSION_ACK":
                ack = m
            elif m.get_type() == "STATUSTEXT":
                text = m.text if "timed out" in m.text else text
            else:
                assert m.seq == 3
                retries += 1
        assert ack is not None and ack.type == M.MAV_MISSION_OPERATION_CANCELLED
        assert retries == 1 + 6                                  # the request for item 3, re-sent 6 times
        assert time.monotonic() - t0 < 6.0                     # 6 retries x 0.5 s wall, then cancelled
        assert text == "mission upload timed out; mission unchanged"      # to the GCS that was uploading
        g.close()
        assert len(v.mission_download()) == 3                   # unchanged
        new = [MissionItem(16, x=34.7107, y=-86.7505 + 1e-5 * i, z=5.0) for i in range(5)]
        v.mission_upload(new)
        got = v.mission_download()
        assert len(got) == 5 and all(math.isclose(a.y, b.y, abs_tol=1e-7) for a, b in zip(got, new))


# ---- 20 % datagram loss -----------------------------------------------------------------------------

def test_param_and_mission_upload_through_a_link_dropping_20_percent():
    cport = free_udp_port()
    relay = UdpRelay(cport, drop=0.2, seed=11)
    try:
        with sitl(speedup=2, seed=9, extra_args=["--gcs", f"udpout:127.0.0.1:{relay.port}"]) as v:
            g = RawGcs(f"udpin:127.0.0.1:{cport}")
            try:
                g.wait_vehicle()
                values = {"FS_GCS_HOVER": 4.5, "FS_GCS_TO": 7.0, "MIS_TAKEOFF_ALT": 3.5, "RTL_ALT": 12.0,
                          "HDG_KP": 1.25}
                for name, value in values.items():
                    assert g.param_set(name, value) == value
                table = g.param_list()
                assert len(table) == len(v.param_list())
                byname = {n: val for n, val in table.values()}
                assert all(byname[n] == val for n, val in values.items())
                items = mission_items_int(20)
                attempts = []
                for _ in range(3):                              # a real GCS starts again after a cancel
                    attempts.append(g.mission_upload(items))
                    if attempts[-1] == M.MAV_MISSION_ACCEPTED:
                        break
                assert attempts[-1] == M.MAV_MISSION_ACCEPTED, attempts
                back = g.mission_download()
                assert [(m.seq, m.x, m.y) for m in back] == [(m.seq, m.x, m.y) for m in items]
                assert len(v.mission_download()) == 20          # the clean link agrees
            finally:
                g.close()
        assert relay.dropped["up"] > 0 and relay.dropped["down"] > 10      # both directions lost datagrams
        ratio = sum(relay.dropped.values()) / (sum(relay.dropped.values()) + sum(relay.passed.values()))
        assert 0.15 < ratio < 0.25
    finally:
        relay.close()


# ---- kill -9 during writes ------------------------------------------------------------------------

def autopilot_alone(wd: Path, gcs_port: int) -> subprocess.Popen:
    """The autopilot process without a plant (it keeps its ground links on the wall clock)."""
    cmd = [sys.executable, "-u", "-m", "autopilot", "--no-default-links", "--tcp", "0",
           "--plant-port", str(free_udp_port()), "--gcs", f"udpout:127.0.0.1:{gcs_port}", "--workdir", str(wd)]
    log = open(wd.parent / "autopilot.log", "ab")
    try:
        return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    finally:
        log.close()


def read_store(wd: Path) -> tuple[dict, list]:
    """Both files parse completely (or do not exist yet)."""
    params = json.loads((wd / "params.json").read_text())["params"] if (wd / "params.json").exists() else {}
    mission = json.loads((wd / "mission.json").read_text())["items"] if (wd / "mission.json").exists() else []
    return params, mission


def test_kill_9_during_parameter_and_mission_writes_never_corrupts_the_store(tmp_path):
    wd = tmp_path / "wd"
    wd.mkdir()
    rng = random.Random(5)
    sizes = (4, 9)
    sent_values = {5.0}                       # FS_GCS_TO default
    for round_ in range(5):
        port = free_udp_port()
        p = autopilot_alone(wd, port)
        g = RawGcs(f"udpin:127.0.0.1:{port}")
        try:
            g.wait_vehicle(15)
            # what the last kill left must be whole and be what the process serves now
            params, mission = read_store(wd)
            assert len(list(wd.glob(".*.tmp"))) == 0            # a killed writer's temp files are cleaned on load
            if params:
                assert params["FS_GCS_TO"] in sent_values
            assert len(mission) in (0,) + sizes
            g.mav.send(M.MAVLink_param_request_read_message(1, 1, b"FS_GCS_TO", -1))
            pv = g.recv("PARAM_VALUE", 5.0, lambda m: m.param_id == "FS_GCS_TO")
            assert pv is not None and pv.param_value == params.get("FS_GCS_TO", 5.0)
            assert len(g.mission_download()) == len(mission)
            # hammer both stores, and kill -9 at a random moment
            kill_at = time.monotonic() + rng.uniform(0.3, 0.9)
            k = 0
            while time.monotonic() < kill_at:
                value = 6.0 + (k % 50) * 0.5 + round_ * 0.01
                sent_values.add(f32(value))                      # what the wire carries
                g.mav.send(M.MAVLink_param_set_message(1, 1, b"FS_GCS_TO", value, M.MAV_PARAM_TYPE_REAL32))
                if k % 5 == 0:
                    g.mission_upload(mission_items_int(sizes[(k // 5) % 2]), timeout_s=2.0)
                k += 1
            os.kill(p.pid, signal.SIGKILL)
            p.wait(5)
        finally:
            g.close()
            end_process(p)
        read_store(wd)                                          # parses after every kill
    # a last start reads the survivors back
    port = free_udp_port()
    p = autopilot_alone(wd, port)
    g = RawGcs(f"udpin:127.0.0.1:{port}")
    try:
        g.wait_vehicle(15)
        params, mission = read_store(wd)
        assert params["FS_GCS_TO"] in sent_values and len(mission) in sizes
        assert len(g.mission_download()) == len(mission)
    finally:
        g.close()
        end_process(p)


# ---- GCS heartbeat loss in flight ----------------------------------------------------------------------

def _airborne_with_a_quick_gcs_failsafe(v, hover_s):
    """GCS loss after 1 s (simulated; 3 s wall too), hover ``hover_s`` before RTL; take off to 3 m."""
    v.param_set("FS_GCS_TO", 1.0)
    v.param_set("FS_GCS_HOVER", hover_s)
    v.wait_armable(timeout_sim_s=60, timeout_wall_s=30)
    v.arm()
    v.takeoff(3.0)
    v.wait_until(lambda v: (v.altitude_rel_m or 0) > 1.5, timeout_sim_s=40, timeout_wall_s=30, what="airborne")


def test_gcs_heartbeat_loss_in_flight_hovers_then_returns():
    with sitl(speedup=4, seed=10) as v:
        _airborne_with_a_quick_gcs_failsafe(v, hover_s=3.0)
        v._maybe_heartbeat = lambda: None          # the ground station goes silent (it sends nothing else)
        silent_sim = v.sim_time_s
        lost = v.wait_until(lambda v: next((s for s in v.statustexts if "GCS lost" in s.text), None),
                            timeout_sim_s=60, timeout_wall_s=15, what="STATUSTEXT GCS lost")
        assert "hover, then RTL" in lost.text
        assert lost.t_s - silent_sim >= 1.0                    # FS_GCS_TO simulated (and 3 s wall)
        modes = []

        def rtl(v):
            modes.append(v.mode)
            return v.mode == "AUTO_RTL" or v.mode == "AUTO.RTL"
        v.wait_until(rtl, timeout_sim_s=30, timeout_wall_s=20, what="RTL after FS_GCS_HOVER")
        assert v.sim_time_s - lost.t_s >= 3.0 - 0.2
        assert any(m and "LOITER" in m for m in modes)         # it hovered first


def test_gcs_loss_is_not_masked_by_garbage_on_the_link():
    """Only a ground station's HEARTBEAT proves it alive: line noise on its link must not hold off the failsafe."""
    with sitl(speedup=8, seed=10) as v:
        _airborne_with_a_quick_gcs_failsafe(v, hover_s=30.0)
        out_link = next(iter(v._conn.clients))
        v._maybe_heartbeat = lambda: None
        noise = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            deadline = time.monotonic() + 8.0
            while time.monotonic() < deadline and not any("GCS lost" in s.text for s in v.statustexts):
                noise.sendto(b"\x00\x01not mavlink", out_link)        # a line-noise datagram every 0.3 s
                v.wait_for_update(0.3)
        finally:
            noise.close()
        assert any("GCS lost" in s.text for s in v.statustexts)
