"""The whole two-process SITL in lockstep is deterministic: the same seed gives the same truth and estimate.

``minirotor sitl --speedup 0 --exit-after 8`` (gusty wind, the report's sensors),
twice with one seed and once with another; the autopilot's tlog holds every
SIM_STATE (the plant's truth, forwarded) and ATTITUDE (its estimate) it sent.
Their payloads must be equal run for run, whatever the machine's load did to
the timing, and differ for another seed.  The same holds for the plant packing
one or two samples a datagram (link/hil.py, "Datagrams").
"""
import subprocess
import sys

from gcs_tools.testing import end_processes, free_udp_port

SIM_S = 8.0


WORLD = ["--sensors", "report", "--wind", "3,270,1"]


def run(tmp_path, seed: int) -> dict[str, list[bytes]]:
    wd = tmp_path / f"run{seed}-{len(list(tmp_path.iterdir()))}"
    cmd = [sys.executable, "-m", "link.cli", "sitl", "--speedup", "0", "--exit-after", str(SIM_S),
           "--seed", str(seed), *WORLD, "--no-default-links", "--tcp", "0",
           "--plant-port", str(free_udp_port()), "--gcs", f"udpout:127.0.0.1:{free_udp_port()}",
           "--workdir", str(wd), "--quiet"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
    assert "run complete" in out.stdout, out.stdout + out.stderr
    return payloads(wd / "logs" / "0001.tlog")


def run_split(tmp_path, seed: int, batch: int) -> dict[str, list[bytes]]:
    """The plant and the autopilot started one by one, the plant packing ``batch`` samples a datagram."""
    wd = tmp_path / f"split{seed}-{batch}"
    port = str(free_udp_port())
    plant = subprocess.Popen([sys.executable, "-m", "plant", "--plant-port", port, "--speedup", "0", "--seed",
                              str(seed), *WORLD, "--batch", str(batch)],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        out = subprocess.run([sys.executable, "-m", "autopilot", "--plant-port", port, "--exit-after", str(SIM_S),
                              "--no-default-links", "--tcp", "0", "--gcs", f"udpout:127.0.0.1:{free_udp_port()}",
                              "--workdir", str(wd)], capture_output=True, text=True, timeout=240)
    finally:
        end_processes([plant])
    assert out.returncode == 0, out.stdout + out.stderr
    return payloads(wd / "logs" / "0001.tlog")


def payloads(tlog) -> dict[str, list[bytes]]:
    """The SIM_STATE and ATTITUDE payloads of a tlog, in order."""
    got: dict[str, list[bytes]] = {"SIM_STATE": [], "ATTITUDE": []}
    ids = {108: "SIM_STATE", 30: "ATTITUDE"}
    data = tlog.read_bytes()      # records: 8-byte time stamp, one MAVLink 2 frame
    i = 0
    while i + 8 + 12 <= len(data) and data[i + 8] == 0xFD:
        f = i + 8
        n = 12 + data[f + 1] + (13 if data[f + 2] & 1 else 0)
        name = ids.get(data[f + 7] | data[f + 8] << 8 | data[f + 9] << 16)
        if name:
            got[name].append(data[f + 10:f + 10 + data[f + 1]])   # the payload (headers carry sequence numbers)
        i = f + n
    assert i == len(data)
    return got


def test_same_seed_same_trajectory_and_estimate(tmp_path):
    a, b, c = run(tmp_path, 3), run(tmp_path, 3), run(tmp_path, 4)
    n = min(len(a["SIM_STATE"]), len(b["SIM_STATE"]))
    assert n >= 0.8 * 4 * SIM_S                     # SIM_STATE streams at 4 Hz
    assert a["SIM_STATE"][:n] == b["SIM_STATE"][:n]
    m = min(len(a["ATTITUDE"]), len(b["ATTITUDE"]))
    assert m >= 0.8 * 12 * SIM_S
    assert a["ATTITUDE"][:m] == b["ATTITUDE"][:m]
    assert len(set(a["SIM_STATE"][:n])) > n // 2    # the truth moves (gusts on the skids, sensor noise)
    k = min(n, len(c["SIM_STATE"]))
    assert a["SIM_STATE"][:k] != c["SIM_STATE"][:k]


def test_samples_packed_in_datagrams_fly_the_same_flight(tmp_path):
    """The real autopilot: the plant sending 1 or 2 (the default) samples a datagram, the same truth and
    estimate bit for bit (link/hil.py, "Datagrams": packing changes the sends, not which reply acts when)."""
    one, two = run_split(tmp_path, 3, 1), run_split(tmp_path, 3, 2)
    for kind, rate in (("SIM_STATE", 4), ("ATTITUDE", 12)):
        n = min(len(one[kind]), len(two[kind]))
        assert n >= 0.8 * rate * SIM_S
        assert one[kind][:n] == two[kind][:n]
