"""The real plant process over UDP on 127.0.0.1: lockstep determinism and the HIL protocol.

Every process is started here, ended by its PID and waited for; every loop is
bounded in wall time.
"""
import os
import select
import signal
import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

from gcs_tools.testing import end_processes
from link import hil
from link.mavlink import mavlink, new_codec, parse_datagram

ROOT = Path(__file__).resolve().parents[2]
ENV = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONUNBUFFERED="1")


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def plant(*args, port=None):
    port = port or free_port()
    proc = subprocess.Popen([sys.executable, "-m", "plant", "--plant-port", str(port), *args],
                            cwd=ROOT, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ready, _, _ = select.select([proc.stdout], [], [], 20.0)
        first = proc.stdout.readline() if ready else ""
        assert first.startswith(f"plant: listening on udp 127.0.0.1:{port}"), (first, proc.poll())
        proc.first_line = first
        yield proc, port
    finally:
        end_processes([proc])


def run_responder(port, samples=1200, datagrams=False):
    """The hash of the frames of every sample (and how many datagrams brought them, if asked)."""
    out = subprocess.run([sys.executable, "-m", "plant.responder", "--plant-port", str(port),
                          "--samples", str(samples), "--timeout", "60"],
                         cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=90)
    assert out.returncode == 0, out.stderr
    words = out.stdout.split()
    return (words[3], int(words[5])) if datagrams else words[3]


def test_lockstep_is_deterministic_byte_for_byte():
    hashes = []
    for seed in (11, 11, 12):
        with plant("--seed", str(seed), "--speedup", "0", "--sensors", "report",
                   "--wind", "3,250,1.5") as (proc, port):
            hashes.append(run_responder(port, 1200))
    assert hashes[0] == hashes[1]
    assert hashes[0] != hashes[2]


def test_samples_packed_in_datagrams_give_the_same_frames_and_truth():
    """``--batch``: 1, 2 (the default at latency 4) or 5 (latency + 1) samples a datagram, same frames (sensor,
    GPS, SIM_STATE truth, sequence numbers) for the same seed: packing changes the sends, not the run."""
    got = {}
    for batch in (1, 2, 5):
        with plant("--seed", "11", "--speedup", "0", "--sensors", "report", "--wind", "3,250,1.5",
                   "--latency", "4", "--batch", str(batch)) as (proc, port):
            assert f"latency 4 samples, {batch} a datagram" in proc.first_line
            got[batch] = run_responder(port, 1200, datagrams=True)
    assert got[1][0] == got[2][0] == got[5][0]
    for batch, (_, datagrams) in got.items():
        assert datagrams == -(-1200 // batch)       # fixed packing: samples (j-1)B+1 .. jB in datagram j


class Autopilot:
    """The test's own autopilot end: one UDP socket, a codec, received samples by index."""

    def __init__(self, port):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.plant = ("127.0.0.1", port)
        self.codec = new_codec(1, 1)
        self.raw = {}            # t_us -> first datagram bytes
        self.copies = {}         # t_us -> times received
        self.gps = []
        self.truth = []
        self.texts = []
        self.replied = set()

    def heartbeat(self):
        self.sock.sendto(mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_HELICOPTER, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0, 0, 3).pack(self.codec), self.plant)

    def reply(self, t_us, armed=False, throttle=0.0):
        self.replied.add(t_us)
        cmd = hil.ActuatorCommand(t_us, (0.0, 0.0, 0.0), 0.0, throttle, armed)
        self.sock.sendto(hil.encode_actuators(cmd).pack(self.codec), self.plant)

    def receive(self, wall_s, idle=None):
        """Collect datagrams for ``wall_s`` (or until none came for ``idle`` s after the first);
        return the sensor times received."""
        got = []
        end = time.monotonic() + wall_s
        while (left := end - time.monotonic()) > 0:
            r, _, _ = select.select([self.sock], [], [], left if (idle is None or not got) else min(idle, left))
            if not r:
                break
            data = self.sock.recv(65535)
            msgs, bad = parse_datagram(self.codec, data)
            assert bad == 0
            for m in msgs:
                kind = m.get_type()
                if kind == "HIL_SENSOR":
                    got.append(m.time_usec)
                    self.copies[m.time_usec] = self.copies.get(m.time_usec, 0) + 1
                    if m.time_usec in self.raw:
                        assert self.raw[m.time_usec] == data          # re-sent unchanged
                    else:
                        self.raw[m.time_usec] = data
                        assert m.fields_updated & 0x1FFF == 0x1FFF
                elif kind == "HIL_GPS" and self.copies.get(m.time_usec, 0) == 1:
                    self.gps.append(hil.decode_gps(m))
                elif kind == "SIM_STATE":
                    self.truth.append(m)
                elif kind == "STATUSTEXT":
                    self.texts.append(m.text)
        return got

    def serve(self, n, wall_s=10.0):
        """Answer samples, in order, until ``n`` new ones have been answered."""
        answered = 0
        end = time.monotonic() + wall_s
        while answered < n and time.monotonic() < end:
            for t in sorted(set(self.receive(0.5, idle=0.0)) | (set(self.raw) - self.replied)):
                if t not in self.replied and answered < n:
                    self.reply(t)
                    answered += 1
        return answered


def test_protocol_as_an_autopilot_would_drive_it():
    rate, lat = 120, 2
    with plant("--speedup", "0", "--latency", str(lat), "--rate", str(rate), "--sensors", "typical",
               "--warn-after", "0.5") as (proc, port):
        ap = Autopilot(port)
        ap.heartbeat()
        # pipelined lockstep: exactly latency + 1 samples before the first reply is needed
        expected = [hil.sample_time_us(k, rate) for k in range(1, lat + 2)]
        end = time.monotonic() + 10.0
        while len(ap.raw) < len(expected) and time.monotonic() < end:
            ap.receive(0.1, idle=0.0)
        ap.receive(0.3)                                    # and then nothing new
        first = sorted(ap.raw)
        assert first == expected
        # unanswered samples are re-sent (same bytes, checked in receive), nothing new is produced
        end = time.monotonic() + 10.0
        while max(ap.copies.values()) < 3 and time.monotonic() < end:
            ap.receive(0.1, idle=0.0)
        assert max(ap.copies.values()) >= 3 and sorted(ap.raw) == expected
        # malformed and unexpected datagrams are counted and ignored
        ap.sock.sendto(b"\xfd\x09garbage-not-mavlink", ap.plant)
        ap.sock.sendto(mavlink.MAVLink_param_request_list_message(1, 1).pack(ap.codec), ap.plant)
        for t in first:
            ap.reply(t)
        assert ap.serve(240 - len(first)) == 240 - len(first)
        ap.receive(0.2)
        times = sorted(ap.raw)
        assert times[:240] == [hil.sample_time_us(k, rate) for k in range(1, 241)]
        assert max(times) <= hil.sample_time_us(240 + lat + 1, rate)
        # GPS at 5 Hz, truth at 30 Hz with both position forms and the quaternion
        gps_times = sorted({g.t_us for g in ap.gps if g.t_us <= 2_000_000})
        assert len(gps_times) == 10
        truth = [m for m in ap.truth if m.lat_int]
        assert len({round(m.lat_int) for m in truth}) >= 1 and len(ap.truth) >= 55
        m = truth[-1]
        assert abs(m.lat_int / 1e7 - m.lat) < 2e-5 and abs(m.lon_int / 1e7 - m.lon) < 2e-5   # float32 vs degE7
        assert abs(m.q1 ** 2 + m.q2 ** 2 + m.q3 ** 2 + m.q4 ** 2 - 1) < 1e-6
        assert abs(m.yaw - (-142.0 / 180 * 3.141592653589793)) < 0.01        # nose at the home heading
        # a silent autopilot: the plant waits (bounded), warns once, keeps its state
        last = max(ap.raw)
        ap.receive(1.0)
        assert max(ap.raw) == last
        # a new autopilot announces itself and gets the unanswered samples
        ap.sock.close()
        ap2 = Autopilot(port)
        ap2.heartbeat()
        resent = ap2.receive(5.0, idle=0.1)
        assert resent and max(resent) == last
        assert ap2.serve(120) == 120
        assert max(ap2.raw) > last
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=10)
        ap2.sock.close()
    assert proc.returncode == 0, err
    lines = out.strip().splitlines()
    warnings = [x for x in lines if "no HIL_ACTUATOR_CONTROLS" in x]
    resumed = [x for x in lines if "answering again" in x]
    assert any("sample 241 " in x for x in warnings)                # one line per stall, not per re-send
    assert len(warnings) == len(resumed) <= 2
    summary = lines[-1]
    assert summary.startswith("plant: stopped") and " 0 malformed" not in summary
    assert " 0 unexpected" not in summary


def test_port_in_use_is_a_one_line_error():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        out = subprocess.run([sys.executable, "-m", "plant", "--plant-port", str(port)],
                             cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=30)
    assert out.returncode == 2
    err = out.stderr.strip().splitlines()
    assert len(err) == 1 and str(port) in err[0] and "--instance" in err[0]


def test_sigint_while_waiting_for_an_autopilot_exits_cleanly():
    with plant() as (proc, port):            # it printed "listening": its signal handlers are in place
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=10)
    assert proc.returncode == 0 and "Traceback" not in err
    assert "plant: stopped at t=0.000 s" in out


def test_free_running_does_not_wait_for_replies():
    with plant("--free-running", "--speedup", "4") as (proc, port):
        ap = Autopilot(port)
        ap.heartbeat()
        got = ap.receive(0.6)
        ap.sock.close()
    assert 20 < len(set(got)) < 600           # about 0.6 s x 4 x 120 Hz (less on a loaded machine), never stuck at 3


@pytest.mark.parametrize("bad", [["--wind", "3"], ["--home", "95,0,0,0"], ["--sensors", "noisy"]])
def test_bad_options_are_usage_errors(bad):
    out = subprocess.run([sys.executable, "-m", "plant", "--plant-port", str(free_port()), *bad],
                         cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=30)
    assert out.returncode == 2 and "Traceback" not in out.stderr and out.stderr.strip()


_START = """
import hashlib, sys
from plant.process import import_numba_without_blas
if sys.argv[1] == "without":
    import_numba_without_blas()
from plant.model import Helicopter
heli = Helicopter(sensors="report", seed=5, wind=(3.0, 250.0, 1.5))
started_with_linalg = "scipy.linalg" in sys.modules
heli.reset_hover()                   # the trim's scipy.optimize imports scipy.linalg after the start
cmd = heli.hover_trim()
frames = "".join(repr(heli.step(cmd)) for _ in range(480))
print(started_with_linalg, hashlib.sha1(frames.encode()).hexdigest())
"""


def test_the_plant_starts_without_scipy_linalg_and_flies_the_same():
    """plant.process loads numba's registries with no BLAS (no scipy.linalg at start): the same samples."""
    out = {}
    for how in ("without", "with"):
        run = subprocess.run([sys.executable, "-c", _START, how], cwd=ROOT, env=ENV, capture_output=True,
                             text=True, timeout=120)
        assert run.returncode == 0, run.stderr
        out[how] = run.stdout.split()
    assert out["without"][0] == "False"
    assert out["with"][0] == "True"          # numba's own BLAS check: what the plant's start is spared
    assert out["without"][1] == out["with"][1]
