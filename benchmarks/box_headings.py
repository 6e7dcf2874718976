"""The box mission of ``make sitl`` at every home heading, with the ``typical`` (uncalibrated) compass.

Issue 10: with the realistic hard iron (28 % of the field) the box mission must complete
and nothing may limit-cycle.  The heading error of an uncalibrated hard iron depends on the
heading (-25..+32 deg around the circle), so the vehicle is placed at each heading in
turn.  Each run, real processes in lockstep: arm, the 15 m box of
``tests/missions/test_missions.py`` (3 s holds), then 25 s of hover at its last corner.
Printed per heading: whether every item was reached, the largest true tilt in flight, and over
the hover after the mission (from 5 s on) the 95 % true distance from the corner, the largest
true tilt and the mean heading error (ATTITUDE - SIM_STATE).  A limit cycle shows as metres
and tens of degrees there (``cycling``: a hover tilt above 20 deg; a steady hover here stays
below 10).

By default the compass check at arming (EST_MAG_CHECK) finds the uncalibrated compass and the
MEKF with body-field states flies; ``--param EST_MAG_CHECK=0`` flies EST_TYPE (the tilt/compass)
with the compass as it reads, as before the check (docs/estimators.md).

    python benchmarks/box_headings.py [--seed 12] [--wind 3,270,1] [--param EST_MAG_CHECK=0]
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from autopilot.estimation import EST_TYPE  # noqa: E402
from gcs_tools import MissionItem  # noqa: E402
from gcs_tools.errors import GcsError  # noqa: E402
from gcs_tools.testing import sitl  # noqa: E402
from link import geo  # noqa: E402

HEADINGS_DEG = (-180, -135, -90, -45, 0, 45, 90, 135)
CORNERS = ((15.0, 0.0), (15.0, 15.0), (0.0, 15.0), (0.0, 0.0))
ALT_M = 9.144
HOLD_S = 3.0
HOVER_S = 25.0
CYCLING_TILT_DEG = 20.0


def _ne(v, lat, lon, alt):
    h = v.home_or_request()
    n, e, _ = geo.geodetic_to_ned(lat, lon, alt, h.lat_deg, h.lon_deg, h.alt_m)
    return n, e


def fly(heading_deg: float, seed: int, wind: str | None, params: dict, lockstep_s: float | None = None) -> dict:
    """One heading's flight; ``lockstep_s`` paces the simulator by this script (tests: every message seen)."""
    home = (*geo.DEFAULT_HOME[:3], heading_deg)
    rec = []

    def sample(v):
        a, t = v.attitude, v.truth
        if a is not None and t is not None:
            n, e = _ne(v, t.lat_deg, t.lon_deg, t.alt_m)
            rec.append((v.sim_time_s, math.degrees(math.acos(math.cos(t.roll_rad) * math.cos(t.pitch_rad))),
                        math.degrees(math.remainder(a.yaw_rad - t.yaw_rad, math.tau)), math.hypot(n, e)))

    with sitl(speedup=0, seed=seed, home=home, wind=wind, start_timeout_s=120.0, lockstep_s=lockstep_s) as v:
        v.wait_armable(timeout_sim_s=60)
        for name, value in params.items():
            v.param_set(name, value)
        v.wait_sim_s(4.0)                     # an EST_TYPE change aligns first
        h = v.home_or_request()
        items = []
        for n, e in CORNERS:
            lat, lon, _ = geo.ned_to_geodetic(n, e, 0.0, h.lat_deg, h.lon_deg, h.alt_m)
            items.append(MissionItem.waypoint(lat, lon, ALT_M, hold_s=HOLD_S))
        v.mission_upload(items)
        result = "ok"
        try:
            v.arm()
            v.mission_start()
            for seq in range(len(CORNERS)):
                v.wait_until(lambda v: (sample(v), seq in v.mission_reached_all)[1], timeout_sim_s=90)
        except GcsError as e:
            text = str(e).splitlines()[0]
            result = text.split("vehicle said: ")[-1].rstrip(")")[:70]
        t_done = v.sim_time_s
        if v.armed:
            v.wait_until(lambda v: (sample(v), v.sim_time_s > t_done + HOVER_S)[1], timeout_sim_s=HOVER_S + 10)
        fallback = any("flying the MEKF" in s.text for s in v.statustexts)      # the arming check's choice
        flew = "MEKF (compass check)" if fallback else EST_TYPE(int(v.param_get("EST_TYPE"))).name
    r = np.array(rec) if rec else np.zeros((0, 4))
    after = r[r[:, 0] > t_done + 5.0] if len(r) else r
    return {"result": result, "estimator": flew, "tilt_max": float(r[:, 1].max()) if len(r) else math.nan,
            "hover_p95_m": float(np.percentile(after[:, 3], 95)) if len(after) else math.nan,
            "hover_tilt_max": float(after[:, 1].max()) if len(after) else math.nan,
            "hover_heading_err": float(after[:, 2].mean()) if len(after) else math.nan}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seed", type=int, default=12)
    p.add_argument("--wind", default=None)
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE")
    a = p.parse_args()
    params = {k: float(x) for k, x in (s.split("=", 1) for s in a.param)}
    print(f"seed {a.seed}, wind {a.wind or 'calm'}, params {params or 'defaults'}")
    print(f"{'heading':>7} {'max tilt':>8} {'hover 95% m':>11} {'hover tilt':>10} {'heading err':>11}  "
          f"{'estimator':<20}  result")
    for hdg in HEADINGS_DEG:
        f = fly(hdg, a.seed, a.wind, params)
        print(f"{hdg:>7} {f['tilt_max']:>8.1f} {f['hover_p95_m']:>11.2f} {f['hover_tilt_max']:>10.1f}"
              f" {f['hover_heading_err']:>11.1f}  {f['estimator']:<20}  {f['result']}"
              f"{'; cycling' if f['hover_tilt_max'] > CYCLING_TILT_DEG else ''}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
