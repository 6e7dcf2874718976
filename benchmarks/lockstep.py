"""Script-lockstep speed: wall time per held step, and simulated seconds per wall second.

    python benchmarks/lockstep.py [--steps 0.1,0.25,1.0] [--n 100] [--runs 3] [--baseline TREE]

A script that paces the simulator (``--gcs-lockstep`` + ``Vehicle.lockstep``:
the mission tests, ``minirotor demo report-flight --speedup 0``, campaigns'
process mode) pays one MAV_CMD_SIM_RUN_UNTIL round trip per step.  For each
step length: the two-process SITL (``minirotor sitl --speedup 0``, report
sensors, calm, seed 3), disarmed and armable, then ``--n`` steps of
``wait_sim_s(step)`` timed on the wall clock; median of ``--runs`` runs.

``--baseline TREE`` runs the same code in another checkout, interleaved run by
run (its own ``gcs_tools`` and processes), so that both trees share the load.
Prints, does not assert.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# Run inside the tree under test (old trees have no ``sitl(lockstep_s=...)``: use the flag and the method).
CHILD = r"""
import json, sys, time
from gcs_tools.testing import sitl
step, n = float(sys.argv[1]), int(sys.argv[2])
with sitl(speedup=0, seed=3, sensors="report", wind="0,0,0", extra_args=["--gcs-lockstep"]) as v:
    v.lockstep(step)
    v.wait_armable(timeout_sim_s=60)
    t0, s0 = time.monotonic(), v.lockstep_time_s
    for _ in range(n):
        v.wait_sim_s(step)
    wall = time.monotonic() - t0
    print(json.dumps({"ms_per_step": 1000 * wall / n, "speed": (v.lockstep_time_s - s0) / wall}))
"""


def run(tree: Path, step: float, n: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), PYTHONDONTWRITEBYTECODE="1")
    out = subprocess.run([sys.executable, "-c", CHILD, str(step), str(n)], cwd=tree, env=env,
                         capture_output=True, text=True, timeout=600)
    if out.returncode != 0:
        raise SystemExit(f"{tree}: {out.stderr.strip()[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", default="0.1,0.25,1.0", help="step lengths, simulated seconds")
    ap.add_argument("--n", type=int, default=100, help="steps per run")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--baseline", type=Path, help="another checkout, run interleaved with this one")
    a = ap.parse_args()
    trees = [("now", ROOT)] + ([("baseline", a.baseline.resolve())] if a.baseline else [])
    print(f"script lockstep, {a.n} steps a run, median of {a.runs} runs; load %.2f %.2f %.2f" % os.getloadavg())
    for step in (float(s) for s in a.steps.split(",")):
        got = {name: [] for name, _ in trees}
        for _ in range(a.runs):
            for name, tree in trees:
                got[name].append(run(tree, step, a.n))
        line = [f"step {step:g} s:"]
        for name, _ in trees:
            ms = statistics.median(r["ms_per_step"] for r in got[name])
            x = statistics.median(r["speed"] for r in got[name])
            line.append(f"{name} {ms:.2f} ms/step x{x:.1f}")
        if a.baseline:
            ratio = statistics.median(r["speed"] for r in got["now"]) / \
                statistics.median(r["speed"] for r in got["baseline"])
            line.append(f"ratio {ratio:.1f}x")
        print("  ".join(line) + "; load %.2f" % os.getloadavg()[0], flush=True)


if __name__ == "__main__":
    main()
