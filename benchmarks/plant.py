"""Plant throughput: steps per second and simulated seconds per wall second.

    python benchmarks/plant.py [--quick] [--baseline TREE ...]

1. the pure model (``Helicopter.step``) in hover, per sensor profile and rate: wall-clock speed,
   and CPU microseconds per step (``time.process_time``, what a loaded machine changes least); with
   ``--baseline TREE`` (another checkout, e.g. ``git worktree add /tmp/old ff1e4fc``: the plant before
   the realistic IMU) the same cases of that tree's model, interleaved in the same run, and the ratio;
2. the lockstep server with a minimal responder in the same process (MAVLink
   encode/decode both ways, no sockets): the protocol's CPU cost;
3. the real plant process over UDP on 127.0.0.1 with the minimal responder
   process (``python -m plant.responder``), for two pipeline depths.

Targets: the plant alone >= 150x real time at a 200 Hz sensor rate (issue 3), and at 120 Hz with
the realistic IMU (issue 10: the ``report`` and ``typical`` profiles sample at >= 1 kHz through
their anti-alias filter inside every step).
"""
from __future__ import annotations

import argparse
import inspect
import json
import os
import select
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gcs_tools.testing import end_processes  # noqa: E402
from link import hil  # noqa: E402
from link.mavlink import new_codec, parse_datagram  # noqa: E402
from plant.lockstep import HilServer  # noqa: E402
from plant.model import Helicopter  # noqa: E402


def best_of(fn, repeats=5):
    """Best of a few runs: the machine is shared, the minimum is the plant's own cost."""
    return max((fn() for _ in range(repeats)), key=lambda r: r[0])[:2]


def bench_model(rate, sensors, n):
    """Hover in light turbulence, open loop; re-trimmed every 10 simulated seconds so it never crashes.

    Returns (steps per wall second, x real time, CPU us per step).  Self-contained (it runs in
    another tree's interpreter for ``--baseline``).
    """
    import time
    from plant.model import Helicopter
    h = Helicopter(rate_hz=rate, sensors=sensors, wind=(3.0, 200.0, 1.0))
    c = h.hover_trim()
    step = h.step
    chunk = int(10 * rate)
    wall = cpu = 0.0
    done = 0
    while done < n:
        h.reset_hover(20.0)
        m = min(chunk, n - done)
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(m):
            step(c)
        wall += time.perf_counter() - t0
        cpu += time.process_time() - c0
        assert not h.crashed
        done += m
    return n / wall, n / rate / wall, 1e6 * cpu / n


def bench_model_in(tree, rate, sensors, n, repeats):
    """``bench_model`` with ``tree``'s code in a fresh interpreter: best of ``repeats`` (by CPU per step)."""
    code = (inspect.getsource(bench_model) + "import json\n"
            f"print(json.dumps(min((bench_model({rate!r}, {sensors!r}, {n}) for _ in range({repeats})), "
            "key=lambda r: r[2])))")
    out = subprocess.run([sys.executable, "-c", code], cwd=tree, env=dict(os.environ, PYTHONPATH=str(tree)),
                         capture_output=True, text=True, timeout=600)
    if out.returncode:
        return None
    return tuple(json.loads(out.stdout))


def bench_in_memory(rate, n):
    h = Helicopter(rate_hz=rate, sensors="typical")
    srv = HilServer(h, new_codec(1, 25))
    ap = new_codec(255, 1)
    trim = h.hover_trim()
    t0 = time.perf_counter()
    for _ in range(n):
        while not srv.can_step():
            pass
        buf = srv.step()
        for m in parse_datagram(ap, buf)[0]:
            if m.get_type() == "HIL_SENSOR":
                cmd = hil.ActuatorCommand(m.time_usec, trim.swash, trim.tail, trim.throttle, True)
                srv.on_datagram(hil.encode_actuators(cmd).pack(ap))
    wall = time.perf_counter() - t0
    return n / wall, n / rate / wall


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def bench_udp(rate, n, latency):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    port = free_port()
    plant = subprocess.Popen([sys.executable, "-m", "plant", "--plant-port", str(port), "--speedup", "0",
                              "--rate", str(rate), "--latency", str(latency), "--sensors", "typical"],
                             cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True)
    try:
        r, _, _ = select.select([plant.stdout], [], [], 30)
        assert r and plant.stdout.readline().startswith("plant: listening")
        out = subprocess.run([sys.executable, "-m", "plant.responder", "--plant-port", str(port),
                              "--samples", str(n), "--rate", str(rate), "--timeout", "120"],
                             cwd=ROOT, env=env, capture_output=True, text=True, timeout=180)
        wall = float(out.stdout.split()[-1])
    finally:
        end_processes([plant], term_wait_s=10.0)
    return n / wall, n / rate / wall


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--baseline", type=Path, action="append", default=[], metavar="TREE",
                    help="another checkout whose model.step is measured beside this one (repeatable)")
    ap.add_argument("--model-only", action="store_true", help="only the pure model (part 1)")
    args = ap.parse_args(argv)
    n = 4000 if args.quick else 20000
    print("plant benchmark (CPython %s, %d CPUs, load average %.1f; best of repeats)"
          % (sys.version.split()[0], os.cpu_count(), os.getloadavg()[0]))
    base = [t.resolve() for t in args.baseline]
    head = "".join(f" {'base' + str(i + 1) + ' us':>9s} {'ratio':>6s}" for i in range(len(base)))
    print(f"{'case':52s} {'steps/s':>9s} {'x real':>8s} {'CPU us':>8s}{head}")
    for i, t in enumerate(base):
        print(f"  base{i + 1}: {t}")
    for rate in (200, 120):
        for prof in ("ideal", "typical", "report"):
            reps = 3 if base else 8
            sps, x, us = bench_model_in(ROOT, rate, prof, n // 4, reps)
            row = ""
            for t in base:          # interleaved, so that the load is the same for both
                r = bench_model_in(t, rate, prof, n // 4, reps)
                row += f" {r[2]:9.1f} {r[2] / us:6.2f}" if r else f" {'-':>9s} {'-':>6s}"
            flag = "" if x >= 150.0 else "  (below the 150x target)"
            print(f"{f'model.step, {rate} Hz, sensors {prof}':52s} {sps:9.0f} {x:8.1f} {us:8.1f}{row}{flag}",
                  flush=True)
    if base:
        print("  ratio: the baseline's CPU per step over this tree's (> 1: this tree is faster)")
    if args.model_only:
        return
    for rate in (200, 120):
        sps, x = best_of(lambda: bench_in_memory(rate, n // 2))
        print(f"{f'lockstep server + responder in memory, {rate} Hz':52s} {sps:9.0f} {x:8.1f}")
    for rate, lat in ((200, 2), (120, 2), (120, 8)):
        sps, x = best_of(lambda: bench_udp(rate, n // 4, lat), 3)
        print(f"{f'UDP: plant process + responder process, {rate} Hz, latency {lat}':52s} {sps:9.0f} {x:8.1f}")


if __name__ == "__main__":
    main()
