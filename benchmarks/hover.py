"""The report's hover flight test (Sec. VI.F, Figs. 21-24) over consecutive seeds, through the real SITL.

Each run is ``minirotor demo report-flight``: take off from 60 ft N / 8 ft W
of the target at heading -142 deg, fly to the target at 30 ft, settle, hover
60 s, land; sensors ``report``, wind 3 m/s from 270 deg with 1 m/s gusts,
lockstep as fast as the machine allows.  Figures over the hover window
(issue 10), every seed held to all of them:

* own: the vehicle's position estimate (GLOBAL_POSITION_INT) 95 % within
  1.0 m of the target, its own altitude (relative_alt) within +-1.0 m of
  30 ft: what the report's Figs. 21 and 24 plot;
* truth (SIM_STATE): 95 % horizontal error at most the GPS's own 95 % error
  in the same run (GPS_RAW_INT against SIM_STATE) + 1.0 m; altitude within
  +-1.5 m;
* attitude estimate RMS against truth at most 2 deg (worst axis).

    python benchmarks/hover.py [--seeds 8] [--first-seed 1] [--out DIR] [--wind 0,0,0]
"""
from __future__ import annotations

import argparse
import contextlib
import io
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from gcs_tools import plots  # noqa: E402
from gcs_tools.demo import report_flight  # noqa: E402
from link.units import FT_M  # noqa: E402

ALT_M = 30 * FT_M
WIND = "3,270,1"         # the report flight's wind: 3 m/s from 270 deg, 1 m/s gusts
LIMITS = {"own_p95_m": 1.0, "own_alt_max_m": 1.0, "truth_margin_m": 1.0, "truth_alt_max_m": 1.5, "att_rms_deg": 2.0}


def _gps_raw(tlog: Path):
    """(sim time s, lat, lon) of the vehicle's GPS_RAW_INT with a 3D fix; the time from the last time_boot_ms."""
    from gcs_tools import tlog as tlogs
    out, t_now = [], None
    for msg in tlogs.messages(tlog, ["GPS_RAW_INT", "ATTITUDE", "GLOBAL_POSITION_INT", "SYSTEM_TIME"]):
        if msg.get_srcComponent() != 1:
            continue
        tb = getattr(msg, "time_boot_ms", None)
        if tb is not None:
            t_now = tb / 1000.0
        if msg.get_type() == "GPS_RAW_INT" and msg.fix_type >= 3 and t_now is not None:
            out.append((t_now, msg.lat / 1e7, msg.lon / 1e7))
    return np.array(out)


def flight_figures(out_dir: Path, summary: dict) -> dict:
    """The issue-10 figures of one report flight from its tlog and summary."""
    log = plots.read_tlog(out_dir / summary["tlog"])
    w0, w1 = summary["phases"]["hover_window_s"]
    tgt = plots.Home(summary["phases"]["target"][0], summary["phases"]["target"][1], log.home.alt_m)
    pos = log.position
    sel = (pos.t_s >= w0) & (pos.t_s <= w1)
    own = plots._ned(pos.v[sel, 0], pos.v[sel, 1], pos.v[sel, 2], tgt)
    tru = log.truth
    tsel = (tru.t_s >= w0) & (tru.t_s <= w1)
    tned = plots._ned(tru.v[tsel, 3], tru.v[tsel, 4], tru.v[tsel, 5], tgt)
    g = _gps_raw(out_dir / summary["tlog"])
    gsel = (g[:, 0] >= w0) & (g[:, 0] <= w1)
    tlat = np.interp(g[gsel, 0], tru.t_s, tru.v[:, 3])
    tlon = np.interp(g[gsel, 0], tru.t_s, tru.v[:, 4])
    gn = plots._ned(g[gsel, 1], g[gsel, 2], np.full(gsel.sum(), log.home.alt_m), tgt)
    tn = plots._ned(tlat, tlon, np.full(gsel.sum(), log.home.alt_m), tgt)
    gerr = np.hypot(gn[:, 0] - tn[:, 0], gn[:, 1] - tn[:, 1])
    return {
        "own_p95_m": float(np.percentile(np.hypot(own[:, 0], own[:, 1]), 95)),
        "own_alt_max_m": float(np.abs(pos.v[sel, 3] - ALT_M).max()),
        "truth_p95_m": float(np.percentile(np.hypot(tned[:, 0], tned[:, 1]), 95)),
        "gps_p95_m": float(np.percentile(gerr, 95)),
        # true height of the CG above where it rested before take-off (the baro's zero), not above
        # HOME_POSITION's altitude, which is the GPS's first fix (metres of vertical error)
        "truth_alt_max_m": float(np.abs(tru.v[tsel, 5] - tru.v[0, 5] - ALT_M).max()),
        "att_rms_deg": summary["attitude_rms_error_max_deg"],
        "result": summary["result"],
    }


def failures(f: dict) -> list[str]:
    """Which of the issue's figures this flight misses (empty: all met)."""
    bad = []
    if f["result"] != "ok":
        bad.append(f["result"])
    if f["own_p95_m"] > LIMITS["own_p95_m"]:
        bad.append(f"own 95 % {f['own_p95_m']:.2f} m > 1.0")
    if f["own_alt_max_m"] > LIMITS["own_alt_max_m"]:
        bad.append(f"own altitude {f['own_alt_max_m']:.2f} m > 1.0")
    if f["truth_p95_m"] > f["gps_p95_m"] + LIMITS["truth_margin_m"]:
        bad.append(f"truth 95 % {f['truth_p95_m']:.2f} m > GPS {f['gps_p95_m']:.2f} + 1.0")
    if f["truth_alt_max_m"] > LIMITS["truth_alt_max_m"]:
        bad.append(f"true altitude {f['truth_alt_max_m']:.2f} m > 1.5")
    if f["att_rms_deg"] > LIMITS["att_rms_deg"]:
        bad.append(f"attitude RMS {f['att_rms_deg']:.2f} deg > 2")
    return bad


def fly(out: Path, seed: int, wind: str = WIND) -> tuple[dict, dict]:
    with contextlib.redirect_stdout(io.StringIO()):
        s = report_flight(out, speedup=0, seed=seed, sensors="report", wind=wind, log=lambda *_: None,
                          start_timeout_s=120.0)
    return s, flight_figures(out, s)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=8)
    p.add_argument("--first-seed", type=int, default=1)
    p.add_argument("--out", default=None, help="keep each run's figures and tlog here")
    p.add_argument("--wind", default=WIND, metavar="SPEED_M_S,FROM_DEG[,GUST_M_S]",
                   help=f"wind (default {WIND}; 0,0,0 = calm air)")
    a = p.parse_args()
    base = Path(a.out) if a.out else Path(tempfile.mkdtemp(prefix="minirotor-hover-"))
    print(f"{'seed':>4} {'own95 m':>8} {'own alt m':>9} {'truth95 m':>9} {'GPS95 m':>8} {'true alt m':>10}"
          f" {'att deg':>7} {'wall s':>7}  verdict")
    met = 0
    for seed in range(a.first_seed, a.first_seed + a.seeds):
        s, f = fly(base / f"seed{seed}", seed, a.wind)
        bad = failures(f)
        met += not bad
        print(f"{seed:>4} {f['own_p95_m']:>8.2f} {f['own_alt_max_m']:>9.2f} {f['truth_p95_m']:>9.2f}"
              f" {f['gps_p95_m']:>8.2f} {f['truth_alt_max_m']:>10.2f} {f['att_rms_deg']:>7.2f} {s['wall_s']:>7.1f}"
              f"  {'ok' if not bad else '; '.join(bad)}", flush=True)
    print(f"seeds meeting every figure: {met}/{a.seeds}; figures in {base}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
