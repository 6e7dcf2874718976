"""A plant restarted under a hovering autopilot (issue 9 item 6): how soon the autopilot notices.

For each run: the real plant and autopilot processes (lockstep, --speedup 0), take-off to 5 m, the
plant killed by PID and a new one started on the same port.  Printed per run: the wall time from the
new plant's "listening" line to the ground station's "plant restarted" STATUSTEXT (the notice), and
to the autopilot's exit, with its exit status (3).  Target: the notice within 1 s of wall time.

    python benchmarks/plant_restart.py [--runs 3]
"""
from __future__ import annotations

import argparse
import sys
import time

sys.path.insert(0, ".")
from gcs_tools.testing import restart_plant, sitl  # noqa: E402


def _wait(cond, wall_s: float, v) -> float | None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < wall_s:
        if cond():
            return time.monotonic()
        v.wait_for_update(0.01)
    return None


def one_run(seed: int) -> tuple[float | None, float | None, int | None]:
    with sitl(speedup=0, seed=seed, launcher="split") as v:
        v.wait_armable(timeout_sim_s=30, timeout_wall_s=60)
        v.arm()
        v.takeoff(5.0)
        v.wait_until(lambda v: (v.altitude_rel_m or 0) > 1.0, timeout_sim_s=40, timeout_wall_s=120)
        autopilot, log = restart_plant(v)
        t0 = _wait(lambda: "plant: listening" in log.read_text(errors="replace"), 60, v)
        noticed = _wait(lambda: any("plant restarted" in s.text for s in v.statustexts), 20, v)
        exited = _wait(lambda: autopilot.poll() is not None, 20, v)
        return (None if noticed is None else noticed - t0, None if exited is None else exited - t0,
                autopilot.poll())


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=3)
    a = p.parse_args()
    for i in range(a.runs):
        noticed, exited, code = one_run(seed=5 + i)
        fmt = lambda x: "never" if x is None else f"{x:.2f} s"  # noqa: E731
        print(f"run {i}: noticed {fmt(noticed)} after the new plant listened, autopilot exited after "
              f"{fmt(exited)} with status {code}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
