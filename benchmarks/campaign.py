"""Campaign throughput (issue 12, item 6): the three figures, for report-flight campaigns in inprocess mode.

    python benchmarks/campaign.py [--runs 6] [--report-runs 40] [--hover-s 60]

1. ``--runs`` report flights on 1 worker, then on 2: the throughput ratio
   (target >= 1.7x on a 2-core machine); the two tables must be identical.
2. ``--report-runs`` report flights on 2 workers: the campaign's wall time
   (target 3 minutes on a 2-core machine).
3. Spawning plus Dask overhead in that campaign, as a share of run time
   (target <= 10 %): everything the campaign costs that is not inside a run
   (cluster and worker start, imports, scheduling, result transfer, workers
   idle at the end), the summary and figures excepted.

Prints, does not assert.  Wall figures are only meaningful on a quiet
machine, so each is printed with the load average and next to its CPU-time
counterpart: CPU seconds of this process (client, scheduler) plus its
children (the workers), and each run's own ``cpu_s`` from ``runs.csv``.
"""
from __future__ import annotations

import argparse
import csv
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gcs_tools.campaign import driver, summary, table  # noqa: E402

SPEC = """[campaign]
mission = "report-flight"
runs = {runs}
seed = 2008
hover_s = {hover_s}
[vary]
sensors = ["typical", "report"]
wind_m_s = {{uniform = [0.0, 6.0]}}
wind_from_deg = {{uniform = [0.0, 360.0]}}
"params.POS_KP" = [0.10, 0.14, 0.18]
"""


def _cpu() -> float:
    """CPU seconds of this process and of its children that have ended (the LocalCluster's workers)."""
    c = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + c.ru_utime + c.ru_stime


class Timed:
    """``summary.write_summary`` with its own wall and CPU time kept aside (figures are not overhead)."""

    def __init__(self):
        self.real, self.wall, self.cpu = summary.write_summary, 0.0, 0.0

    def __call__(self, out):
        w, c = time.monotonic(), time.process_time()
        try:
            return self.real(out)
        finally:
            self.wall += time.monotonic() - w
            self.cpu += time.process_time() - c


def campaign(runs: int, hover_s: float, workers: int, tmp: Path, name: str) -> dict:
    spec = tmp / f"{name}.toml"
    spec.write_text(SPEC.format(runs=runs, hover_s=hover_s))
    timed = summary.write_summary = Timed()
    load0 = os.getloadavg()[0]
    w0, c0 = time.monotonic(), _cpu()
    try:
        rc = driver.run(spec, tmp / name, workers=workers, mode="inprocess", progress=False, log=lambda *a: None)
    finally:
        summary.write_summary = timed.real
    wall, cpu = time.monotonic() - w0 - timed.wall, _cpu() - c0 - timed.cpu
    with open(tmp / name / "runs.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    run_wall = sum(float(r["wall_s"] or 0) for r in rows)
    run_cpu = sum(float(r["cpu_s"] or 0) for r in rows)
    per_worker: dict[str, float] = {}
    for r in rows:
        per_worker[r["pid"]] = per_worker.get(r["pid"], 0.0) + float(r["cpu_s"] or 0)
    d = {"name": name, "rc": rc, "workers": workers, "runs": len(rows), "ok": sum(r["status"] == "ok" for r in rows),
         "wall": wall, "cpu": cpu, "run_wall": run_wall, "run_cpu": run_cpu, "busiest_cpu": max(per_worker.values()),
         "sim": sum(float(r["sim_s"] or 0) for r in rows), "load": (load0 + os.getloadavg()[0]) / 2,
         "rows": {r["run_id"]: table.comparable(r) for r in rows}}
    print(f"  {name}: {d['runs']} runs ({d['ok']} ok) on {workers} worker(s): {wall:.1f} s wall, load {d['load']:.1f}; "
          f"CPU {cpu:.1f} s of which runs {run_cpu:.1f} s ({run_cpu / max(d['runs'], 1):.2f} s/run, "
          f"{d['sim'] / max(run_cpu, 1e-9):.1f} simulated s per CPU s); summary {timed.cpu:.1f} s CPU", flush=True)
    return d


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=6, help="report flights for the 1-vs-2-worker ratio")
    ap.add_argument("--report-runs", type=int, default=40, help="report flights of the campaign timed on 2 workers")
    ap.add_argument("--hover-s", type=float, default=60.0, help="the measured hover of each flight")
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="minirotor-bench-campaign-"))
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}; report-flight, "
          f"hover {a.hover_s:g} s, inprocess; results in {tmp}", flush=True)

    print(f"1. {a.runs} runs on 1 worker, then on 2")
    one = campaign(a.runs, a.hover_s, 1, tmp, "one-worker")
    two = campaign(a.runs, a.hover_s, 2, tmp, "two-workers")
    same = one["rows"] == two["rows"]
    print(f"   2 workers / 1 worker: {one['wall'] / two['wall']:.2f}x wall (target >= 1.7x; load "
          f"{one['load']:.1f} / {two['load']:.1f}); CPU-bound estimate {one['cpu'] / max(two['busiest_cpu'] + two['cpu'] - two['run_cpu'], 1e-9):.2f}x "
          f"(1-worker CPU over the busier worker's runs plus the campaign's overhead); tables "
          f"{'identical' if same else 'DIFFERENT'}")

    print(f"2. {a.report_runs} runs on 2 workers")
    big = campaign(a.report_runs, a.hover_s, 2, tmp, "campaign")
    bound = max(big["busiest_cpu"], big["cpu"] / 2)
    print(f"   {big['wall'] / 60:.2f} min wall (target 3 min; load {big['load']:.1f}); on a quiet 2-core machine at "
          f"least {bound / 60:.2f} min (the busier worker's run CPU, or the campaign's CPU over 2 cores)")

    over_cpu = big["cpu"] - big["run_cpu"]
    over_wall = big["workers"] * big["wall"] - big["run_wall"]
    print(f"3. spawning + Dask overhead: {over_cpu:.1f} s CPU = {100 * over_cpu / big['run_cpu']:.1f} % of the runs' "
          f"CPU; {over_wall:.1f} worker-s of wall = {100 * over_wall / big['run_wall']:.1f} % of run wall time "
          f"(target <= 10 %; load {big['load']:.1f})")
    print(f"load average {os.getloadavg()[0]:.1f} at the end")
    return 0 if one["rc"] == two["rc"] == big["rc"] == 0 and same else 1


if __name__ == "__main__":
    sys.exit(main())
