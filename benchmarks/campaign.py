"""Campaign throughput: 1 vs 2 inprocess workers, a 40-run report-flight campaign, Dask + spawning overhead.

    python benchmarks/campaign.py [--runs 8] [--report-runs 40] [--skip-report]

Prints, does not assert (targets on a 2-core machine: 2 workers >= 1.7x one
worker; 40 report-flights within 3 minutes; overhead <= 10 % of run time).
Overhead = the share of the workers' wall time not spent flying runs (cluster
start, scheduling, result transfer, idle workers at the end), over the
campaign's wall time; runs' own vehicle start-up is counted in run time and
printed separately.
"""
from __future__ import annotations

import argparse
import csv
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gcs_tools.campaign import driver  # noqa: E402

SHORT = Path(__file__).resolve().parents[1] / "tests" / "campaign" / "short_flight.py"


def campaign(spec_text: str, workers: int, tmp: Path, name: str) -> tuple[float, list[dict]]:
    spec = tmp / f"{name}.toml"
    spec.write_text(spec_text)
    t0 = time.monotonic()
    driver.run(spec, tmp / name, workers=workers, mode="inprocess", progress=False, log=lambda *a: None)
    wall = time.monotonic() - t0
    with open(tmp / name / "runs.csv", newline="") as f:
        return wall, list(csv.DictReader(f))


def report(label: str, wall: float, rows: list[dict], workers: int) -> float:
    run_wall = sum(float(r["wall_s"]) for r in rows if r["wall_s"])
    sim = sum(float(r["sim_s"]) for r in rows if r["sim_s"])
    overhead = 1.0 - run_wall / (workers * wall)
    ok = sum(r["status"] == "ok" for r in rows)
    print(f"{label}: {len(rows)} runs ({ok} ok) on {workers} worker(s) in {wall:.1f} s wall = "
          f"{len(rows) / wall * 60:.2f} runs/min; {sim:.0f} simulated s, x{sim / max(run_wall, 1e-9):.2f} per worker; "
          f"overhead {overhead * 100:.1f} % of worker time")
    return len(rows) / wall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=8, help="runs of the short scripted flight per worker count")
    ap.add_argument("--report-runs", type=int, default=40)
    ap.add_argument("--skip-report", action="store_true", help="skip the report-flight campaign")
    a = ap.parse_args()
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at start")
    tmp = Path(tempfile.mkdtemp(prefix="minirotor-bench-campaign-"))
    short = f'[campaign]\nscript = "{SHORT}"\nruns = {a.runs}\nseed = 11\n[vary]\nwind_m_s = {{uniform = [0.0, 4.0]}}\n'
    r1 = report("short flights", *campaign(short, 1, tmp, "one"), 1)
    r2 = report("short flights", *campaign(short, 2, tmp, "two"), 2)
    print(f"throughput 2 workers / 1 worker: {r2 / r1:.2f}x (target >= 1.7x on 2 cores)")
    if not a.skip_report:
        rf = (f'[campaign]\nmission = "report-flight"\nruns = {a.report_runs}\nseed = 2008\n[vary]\n'
              'sensors = ["typical", "report"]\nwind_m_s = {uniform = [0.0, 6.0]}\n')
        wall, rows = campaign(rf, 2, tmp, "report")
        report("report-flight", wall, rows, 2)
        print(f"{a.report_runs}-run report-flight campaign: {wall / 60:.1f} min wall (target 3 min on 2 cores)")
    print(f"load average {os.getloadavg()[0]:.1f} at the end; results in {tmp}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
