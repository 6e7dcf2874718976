"""Whole-SITL speed, each process's CPU per sample by stage, and the compute floor, in one run.

1. **Whole SITL** (issue 11): ``minirotor sitl --speedup 0 --sensors report
   --wind 3,270,1`` timed from outside, two runs of different ``--exit-after``
   (SHORT and LONG simulated seconds) so that start-up cancels:
   speed = (LONG - SHORT) / (wall(LONG) - wall(SHORT)).  Median of ``--runs``
   pairs.  The links are the default ones (two UDP ground-station links and a
   TCP server) on free ports, so that nothing collides with a running SITL.
   The helicopter stays on the ground, disarmed (nobody arms it); with
   ``--flying`` a client on the first link takes it off to 10 m as soon as it
   may (about 20 simulated s), then goes quiet, so the pairs' difference is
   hover time (``--short`` is then 60 s).
2. **Stages**: the same two processes with stage timers
   (benchmarks/sitl_stages.py): CPU microseconds per 120 Hz sample for decode,
   estimator, INS, control, services and telemetry, encode, and I/O (the rest
   of the process's CPU time: select, recv, sendto, the loop).
3. **Compute floor**: the same plant and the same Vehicle (with the services
   and two links) stepped in one process, no sockets, bytes handed across in
   memory; it flies (arms, climbs to 30 ft, holds).

Then the I/O + codec share of each process's CPU per sample (goal <= 30 %).
The machine's load (``os.getloadavg``) is printed with every figure: on a
shared machine compare trees in the same run (``--tree DIR`` runs another
checkout's code with this script's harness).

    python benchmarks/sitl.py [--short 20|60] [--long 400] [--runs 3] [--stage-s 40] [--floor-s 60]
                              [--baseline TREE] [--repeats 2] [--flying] [--skip-whole]

The long run is 400 simulated s so that the start-up's jitter (about 0.1 s of
wall time) moves a pair's figure by a few per cent, not by 15 % as at 80 s.
``--baseline TREE`` (a checkout of the code before a change) runs every part
for that tree too, interleaved with this one (the whole SITL pair by pair, with
the ratio of each pair), and prints each stage before and after: on a loaded
machine, compare in the same run only.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != ROOT / "benchmarks"]
sys.path.insert(0, str(ROOT))
from gcs_tools.testing import end_processes, free_udp_port  # noqa: E402

WORLD = ["--sensors", "report", "--wind", "3,270,1", "--seed", "1"]


def load() -> str:
    return "load %.2f %.2f %.2f" % os.getloadavg()


def links(gcs_port: int | None = None) -> list[str]:
    """The default links (gcs + api UDP out, a TCP server) on free ports (the gcs one ``gcs_port`` if given)."""
    return ["--no-default-links", "--gcs", f"udpout:127.0.0.1:{gcs_port or free_udp_port()}",
            "--gcs", f"udpout:127.0.0.1:{free_udp_port()}", "--tcp", str(free_udp_port())]


def env(tree: Path) -> dict:
    return dict(os.environ, PYTHONPATH=str(tree), PYTHONUNBUFFERED="1")


def take_off(port: int) -> None:
    """As a ground station on the vehicle's first link: GCS failsafe off (this client goes quiet), arm as soon
    as the vehicle may, take off to 10 m and wait until it is there; then close (nothing reads the streams)."""
    from gcs_tools.vehicle import Vehicle
    v = Vehicle.connect(f"udpin:127.0.0.1:{port}", timeout_s=30.0)
    try:
        v.param_set("FS_GCS_ACT", 0)
        v.wait_armable(timeout_sim_s=120.0, timeout_wall_s=60.0)
        v.arm(timeout_wall_s=30.0)
        v.takeoff(10.0)
        v.wait_altitude(10.0, tol_m=2.0, timeout_sim_s=60.0, timeout_wall_s=60.0)
    finally:
        v.close()


def sitl_wall(tree: Path, sim_s: float, flying: bool = False) -> float:
    """Wall seconds of one ``minirotor sitl --exit-after sim_s`` run, start-up included; ``flying``: armed and
    hovering at 10 m from about 20 simulated s on (:func:`take_off`), else on the ground, disarmed."""
    gcs = free_udp_port()
    with tempfile.TemporaryDirectory() as wd:
        cmd = [sys.executable, "-m", "link.cli", "sitl", "--speedup", "0", "--exit-after", str(sim_s), *WORLD,
               "--plant-port", str(free_udp_port()), *links(gcs), "--workdir", wd, "--quiet"]
        t0 = time.monotonic()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tree,
                                env=env(tree))
        try:
            if flying:
                take_off(gcs)
            out, err = proc.communicate(timeout=sim_s * 5 + 120)
        finally:
            end_processes([proc])
        wall = time.monotonic() - t0
    if "run complete" not in out:
        raise RuntimeError(f"sitl run failed:\n{out}\n{err}")
    return wall


def pair(tree: Path, short: float, long: float, label: str, flying: bool = False) -> float | None:
    """One pair of runs: the speed from the difference of their wall times (None if the load changed)."""
    ws, wl = sitl_wall(tree, short, flying), sitl_wall(tree, long, flying)
    if wl <= ws:             # the load changed between the two runs: no figure from this pair
        print(f"  {label}: {short:g} s in {ws:.2f} s, {long:g} s in {wl:.2f} s -> no figure "
              f"(the longer run was not slower; {load()})", flush=True)
        return None
    x = (long - short) / (wl - ws)
    print(f"  {label}: {short:g} s in {ws:.2f} s, {long:g} s in {wl:.2f} s -> x{x:.1f} ({load()})", flush=True)
    return x


def probe_for(tree: Path, wd: Path) -> Path:
    """This harness's probe (benchmarks/sitl_stages.py); for another tree, copied beside it into ``wd``, not into it."""
    if tree == ROOT:
        return tree / "benchmarks" / "sitl_stages.py"
    probe = wd / "probe" / "benchmarks" / "sitl_stages.py"
    probe.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(ROOT / "benchmarks" / "sitl_stages.py", probe)
    return probe


def stages(tree: Path, sim_s: float) -> tuple[dict, dict]:
    """Both processes with stage timers (benchmarks/sitl_stages.py probe); returns (autopilot, plant) figures."""
    with tempfile.TemporaryDirectory() as wd:
        wd = Path(wd)
        probe = probe_for(tree, wd)
        port = free_udp_port()
        plant = subprocess.Popen([sys.executable, str(probe), "plant", str(wd / "plant.json"), "--",
                                  "--plant-port", str(port), "--speedup", "0", *WORLD],
                                 cwd=tree, env=env(tree), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            time.sleep(1.0)
            subprocess.run([sys.executable, str(probe), "autopilot", str(wd / "ap.json"), "--",
                            "--plant-port", str(port), *links(), "--workdir", str(wd), "--exit-after", str(sim_s)],
                           cwd=tree, env=env(tree), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                           timeout=sim_s * 10 + 120, check=True)
        finally:
            end_processes([plant])
        return json.loads((wd / "ap.json").read_text()), json.loads((wd / "plant.json").read_text())


def floor(tree: Path, sim_s: float) -> dict:
    with tempfile.TemporaryDirectory() as wd:
        out = subprocess.run([sys.executable, str(probe_for(tree, Path(wd))), str(sim_s)], cwd=tree, env=env(tree),
                             capture_output=True, text=True, timeout=sim_s * 10 + 120, check=True)
    return json.loads(out.stdout)


def share(us: dict) -> float:
    """I/O + codec (decode, encode) as a fraction of the process's CPU per sample, the timers' own cost
    left out (it is the probe's, not the process's)."""
    return (us.get("I/O", 0.0) + us.get("decode", 0.0) + us.get("encode", 0.0)) / (us["total"] - us.get("timers", 0.0))


def table(name: str, us: dict) -> None:
    print(f"  {name}: " + ", ".join(f"{k} {v:.1f}" for k, v in us.items() if k != "total")
          + f" | total {us['total']:.1f} us/sample; I/O + codec {100 * share(us):.0f} % (goal <= 30 %)")


def best(runs: list[dict]) -> dict:
    """Per stage, the least CPU per sample over repeated runs (the machine's load only adds)."""
    return {k: min(r[k] for r in runs) for k in runs[0]}


def before_after(name: str, mine: dict, base: dict) -> None:
    print(f"  {name}: {'stage':20s} {'baseline':>9s} {'this':>9s} {'ratio':>6s}")
    for k in mine:
        b = base.get(k, 0.0)
        print(f"  {'':{len(name)}s}  {k:20s} {b:9.1f} {mine[k]:9.1f} {b / mine[k] if mine[k] else 0.0:6.2f}")
    print(f"  {'':{len(name)}s}  {'I/O + codec share':20s} {100 * share(base):8.0f}% {100 * share(mine):8.0f}%")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--short", type=float, default=None, help="simulated s of the short run (20; 60 with --flying)")
    p.add_argument("--long", type=float, default=400.0)
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--stage-s", type=float, default=40.0, help="simulated seconds of the stage-timer run")
    p.add_argument("--floor-s", type=float, default=60.0, help="simulated seconds of the compute floor")
    p.add_argument("--tree", type=Path, default=ROOT, help="the checkout whose code is measured (default: this one)")
    p.add_argument("--baseline", type=Path, default=None, metavar="TREE",
                   help="another checkout measured in the same run, interleaved: before/after per stage")
    p.add_argument("--repeats", type=int, default=2, help="stage and floor runs per tree (the least CPU is kept)")
    p.add_argument("--skip-whole", action="store_true")
    p.add_argument("--flying", action="store_true",
                   help="the whole-SITL pairs with the helicopter armed and hovering at 10 m (a client takes it off, "
                        "then goes quiet) instead of on the ground")
    a = p.parse_args()
    if a.short is None:
        a.short = 60.0 if a.flying else 20.0       # the take-off is over by about 20 simulated s
    tree = a.tree.resolve()
    trees = [tree] + ([a.baseline.resolve()] if a.baseline else [])
    print(f"minirotor SITL benchmark, code from {tree}"
          + (f", baseline {trees[1]}" if a.baseline else "") + f"; {os.cpu_count()} CPUs, {load()}", flush=True)
    if not a.skip_whole:
        print("1. whole SITL, timed from outside (two --exit-after lengths, start-up cancels), "
              + ("flying (armed, hovering at 10 m from about 20 s on):" if a.flying else "on the ground, disarmed:"),
              flush=True)
        speeds: dict = {t: [] for t in trees}
        for i in range(a.runs):         # interleaved pair by pair: both trees see the same hour of the machine
            for t in trees:
                name = "" if not a.baseline else "baseline " if t != tree else "this tree "
                speeds[t].append(pair(t, a.short, a.long, f"{name}pair {i + 1}", a.flying))
        for t in trees:
            got = [x for x in speeds[t] if x is not None]
            med = f"x{statistics.median(got):.1f}" if got else "no figure"
            name = "" if not a.baseline else "baseline: " if t != tree else "this tree: "
            print(f"  {name}whole SITL --speedup 0 --sensors report --wind 3,270,1: median {med} real time "
                  f"(target 120, at least 80 on a quiet 2-core machine) ({load()})", flush=True)
        if a.baseline:
            ratios = [x / b for x, b in zip(speeds[tree], speeds[trees[1]]) if x is not None and b is not None]
            if ratios:
                print("  this tree over the baseline, pair by pair: "
                      + ", ".join(f"{r:.2f}" for r in ratios) + f"; median {statistics.median(ratios):.2f}",
                      flush=True)
    print(f"2. CPU per 120 Hz sample by stage, the real processes over UDP ({a.stage_s:g} simulated s, "
          f"least of {a.repeats}, {load()}):", flush=True)
    runs: dict = {t: [] for t in trees}
    for _ in range(a.repeats):
        for t in trees:                 # interleaved: both trees see the same load
            runs[t].append(stages(t, a.stage_s))
    res = {t: (best([r[0]["us"] for r in runs[t]]), best([r[1]["us"] for r in runs[t]])) for t in trees}
    ap, pl = res[tree]
    table("autopilot", ap)
    table("plant", pl)
    cpu_bound = max(ap["total"], pl["total"])
    print(f"  the busier process bounds a pipelined SITL at x{1e6 / 120 / cpu_bound:.1f} (one core each)", flush=True)
    if a.baseline:
        before_after("autopilot", ap, res[trees[1]][0])
        before_after("plant", pl, res[trees[1]][1])
    print(f"3. compute floor: plant + Vehicle + services in one process, no sockets ({a.floor_s:g} simulated s, "
          f"{load()}):", flush=True)
    fl: dict = {t: [] for t in trees}
    for _ in range(a.repeats):
        for t in trees:
            fl[t].append(floor(t, a.floor_s))
    for t in trees:
        f = min(fl[t], key=lambda r: r["cpu_s"])
        if a.baseline:
            print(f"  {'baseline' if t != tree else 'this tree'}:")
        print(f"  {f['sim_s']:g} s in {f['cpu_s']:.2f} CPU s = x{f['x_cpu']:.1f} on one core "
              f"({1e6 * f['cpu_s'] / f['samples']:.0f} us/sample for both sides); flying: {f['flying']}")
        print("  autopilot: " + ", ".join(f"{k} {v:.1f}" for k, v in f["autopilot_us"].items()) + " us/sample")
        print("  plant: " + ", ".join(f"{k} {v:.1f}" for k, v in f["plant_us"].items()) + " us/sample")
    f = min(fl[tree], key=lambda r: r["cpu_s"])
    print(json.dumps({"autopilot_us": ap, "plant_us": pl, "floor": {k: f[k] for k in (
        "cpu_s", "x_cpu", "autopilot_us", "plant_us")}}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
