"""CPU of one plant start and one autopilot start: what every ``minirotor sitl`` of the test suite pays.

Each process is started as ``minirotor sitl`` starts it (``python -m plant`` / ``python -m autopilot``,
``--speedup 0``, the report's sensors), on free ports, with nothing to fly:

* the plant is ready when it prints "listening" (the model built, numba's kernels loaded);
* the autopilot is ready when its first HEARTBEAT reaches a ground-station socket.

Printed per process, the median of ``--runs``: CPU seconds (user + system, from /proc) to ready, the
CPU of the whole life (ready, then SIGTERM and its exit; ``os.wait4``), and wall seconds to ready.
CPU rather than wall, because the machine is shared; ``--baseline TREE`` (another checkout) runs the same
starts for that tree, interleaved, so that both see the same load.  Under PYTHONDONTWRITEBYTECODE the
figures include compiling the project's modules unless their ``.pyc`` files exist (the suite writes them,
tests/conftest.py).

    python benchmarks/startup.py [--runs 5] [--baseline TREE]
"""
from __future__ import annotations

import argparse
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TICK = os.sysconf("SC_CLK_TCK")


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def _end(proc: subprocess.Popen) -> float:
    """SIGTERM, wait; the CPU seconds of the process's whole life."""
    proc.send_signal(signal.SIGTERM)
    _, _, usage = os.wait4(proc.pid, 0)
    proc.returncode = 0
    return usage.ru_utime + usage.ru_stime


def plant(tree: Path) -> tuple[float, float, float]:
    proc = subprocess.Popen([sys.executable, "-u", "-m", "plant", "--plant-port", str(_free_port()),
                             "--speedup", "0", "--sensors", "report"], cwd=tree, env=_env(tree),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    t0 = time.monotonic()
    for line in proc.stdout:
        if b"listening" in line:
            break
    wall = time.monotonic() - t0
    ready = _cpu_s(proc.pid)
    return ready, _end(proc), wall


def autopilot(tree: Path) -> tuple[float, float, float]:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as gcs, tempfile.TemporaryDirectory() as wd:
        gcs.bind(("127.0.0.1", 0))
        gcs.settimeout(60.0)
        proc = subprocess.Popen([sys.executable, "-u", "-m", "autopilot", "--plant-port", str(_free_port()),
                                 "--gcs", f"udpout:127.0.0.1:{gcs.getsockname()[1]}", "--tcp", "0",
                                 "--no-default-links", "--workdir", wd], cwd=tree, env=_env(tree),
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        t0 = time.monotonic()
        gcs.recvfrom(65535)
        wall = time.monotonic() - t0
        ready = _cpu_s(proc.pid)
        return ready, _end(proc), wall


def _env(tree: Path) -> dict:
    return dict(os.environ, PYTHONPATH=str(tree))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--baseline", type=Path, default=None, help="another checkout, measured interleaved")
    a = p.parse_args()
    trees = [ROOT] + ([a.baseline.resolve()] if a.baseline else [])
    got = {(t, name): [] for t in trees for name in ("plant", "autopilot")}
    for _ in range(a.runs):
        for t in trees:
            got[t, "plant"].append(plant(t))
            got[t, "autopilot"].append(autopilot(t))
    print(f"median of {a.runs}, load {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"{'tree':<28} {'process':<10} {'CPU to ready s':>14} {'CPU whole life s':>16} {'wall to ready s':>15}")
    for (t, name), v in got.items():
        print(f"{str(t):<28} {name:<10} {statistics.median(x[0] for x in v):>14.3f}"
              f" {statistics.median(x[1] for x in v):>16.3f} {statistics.median(x[2] for x in v):>15.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
