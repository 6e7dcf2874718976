"""``minirotor demo report-flight --out DIR``: the report's hover flight test, headless.

The flight (Slegers 2008, Sec. VI.F and Figs. 21-24): the helicopter starts
on the ground 8 ft west and 60 ft north of the target point, nose at -142 deg,
takes off, flies to the target, hovers there at 30 ft, and lands.

Choice made here: **home is the start point** (where ``minirotor sitl`` puts
the helicopter, ``--home``), and the target is 60 ft south and 8 ft east of
home.  The script arms, takes off to 30 ft above home (NAV_TAKEOFF), flies to
the target with DO_REPOSITION at 30 ft and the report's heading of -142 deg, waits
until it is within 20 ft of the target, lets it settle for 10 s, hovers for
``--hover-s`` (60) simulated seconds (the measured window), lands (NAV_LAND) and
waits for the landing.  The whole run is recorded to ``DIR/report-flight.tlog``;
then ``DIR`` gets Figs. 21-24, the estimated-vs-true attitude figure and
``summary.json`` / ``summary.txt`` (95 % horizontal error from the target, the
altitude band and the attitude RMS error against truth, over the hover window).
The script streams SIM_STATE at the plant's 30 Hz and ATTITUDE at 60 Hz, so that
each truth sample meets the estimate of the same sample: at the default 4 Hz the
truth, interpolated, misses the hover's 1.5 Hz attitude motion by about 2 deg RMS
(:func:`gcs_tools.plots.attitude_error`).

The simulator runs in lockstep at ``--speedup`` on free 127.0.0.1 ports and
every process it started is ended by PID (:mod:`gcs_tools.testing`).  At
``--speedup 0`` the script paces it (``--gcs-lockstep``, :mod:`gcs_tools.lockstep`,
in steps of ``LOCKSTEP_S``): unpaced, the simulator runs ahead of the script's
reader, which has the 60 Hz ATTITUDE and 30 Hz SIM_STATE to parse (about 400
frames per simulated second), so under load a command's COMMAND_ACK queues
behind a second of telemetry or more.  Paced, it runs as fast as the machine and
the reader allow, and the same seed flies the same flight bit for bit at any load.  With
``--connect URL`` the same flight is flown on a vehicle that is already running.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from link import hil
from link.geo import geodetic_to_ned, ned_to_geodetic
from link.mavlink import mavlink
from link.units import FT_M

from .errors import CommandRejected, GcsError, NoVehicle, Timeout
from .mission import Home

START_N_FT, START_E_FT = 60.0, -8.0        # start relative to the target (report): 60 ft N, 8 ft W
ALT_FT = 30.0
CIRCLE_FT = 20.0           # the report's circle, 20 ft in diameter (Sec. VI.F)
ARRIVAL_FT = 20.0          # "arrived": within 20 ft of the target
SETTLE_S = 10.0            # after arrival, before the hover window opens
HEADING_DEG = -142.0       # the report's desired heading psi_DES
TRUTH_HZ = hil.DEFAULT_TRUTH_RATE_HZ     # SIM_STATE as often as the plant sends it (30 Hz)
ATTITUDE_HZ = 60.0                       # the fastest telemetry rate: every other 120 Hz sample
LOCKSTEP_S = 0.25          # the script lockstep's step at --speedup 0 (a 100-frame burst per step)


def target_from_home(home: Home) -> Home:
    """The hover target: 60 ft south and 8 ft east of the start (= home)."""
    lat, lon, _ = ned_to_geodetic(-START_N_FT * FT_M, -START_E_FT * FT_M, 0.0, home.lat_deg, home.lon_deg, home.alt_m)
    return Home(lat, lon, home.alt_m)


def horizontal_distance_m(v, target: Home) -> float | None:
    p = v.position
    if p is None:
        return None
    n, e, _ = geodetic_to_ned(p.lat_deg, p.lon_deg, p.alt_m, target.lat_deg, target.lon_deg, target.alt_m)
    return math.hypot(n, e)


def _wait(v, predicate, timeout_sim_s: float, what: str, target: Home) -> None:
    """``v.wait_until``; a timeout says where the vehicle was."""
    try:
        v.wait_until(predicate, timeout_sim_s=timeout_sim_s, what=what)
    except Timeout as e:
        d = horizontal_distance_m(v, target)
        where = f"{d / FT_M:.0f} ft from the target" if d is not None else "without a position"
        alt = v.altitude_rel_m
        raise Timeout(f"{e.detail}; the vehicle is {where}, "
                      f"{'?' if alt is None else f'{alt / FT_M:.0f}'} ft up, mode {v.mode}, "
                      f"{'armed' if v.armed else 'disarmed'}", e.result, e.statustext) from None


def fly_report_flight(v, hover_s: float = 60.0, log=print, phases: dict | None = None,
                      control_telemetry: bool = True) -> dict:
    """Fly the flight test on a connected vehicle.

    ``control_telemetry`` streams every control variable (NAMED_VALUE_FLOAT,
    ``TLM_NVF_SEL`` 2) for Figs. 21-24; a campaign, which draws none, leaves it
    off: those are 60 % of the messages of a flight.  The flight is the same.
    Returns (and fills in as it goes, so a failed flight still tells how far it
    got) ``phases``: home, target, and the simulated times of arming, the hover
    window and the landing.
    """
    phases = {} if phases is None else phases
    alt_m = ALT_FT * FT_M
    v.wait_armable(timeout_sim_s=120.0)
    if control_telemetry and "TLM_NVF_SEL" in v.param_list(timeout_s=10.0):
        v.param_set("TLM_NVF_SEL", 2)    # stream every control variable (alt_ref, psi_ref) for the figures
    # the estimate against the truth of the same instant: truth at the plant's rate, the estimate on every
    # other sample, so each truth sample has the estimate of its own sample (no interpolation of either)
    for msg_id, hz in ((mavlink.MAVLINK_MSG_ID_SIM_STATE, TRUTH_HZ), (mavlink.MAVLINK_MSG_ID_ATTITUDE, ATTITUDE_HZ)):
        try:
            v.set_message_interval(msg_id, hz)
        except CommandRejected as e:         # a vehicle without it: compared at the sparser stream's times
            log(f"stream rate not set ({e}); the attitude is compared at the sparser stream's times")
    home = v.home_or_request()
    target = target_from_home(home)
    phases.update(home=[home.lat_deg, home.lon_deg, home.alt_m], target=[target.lat_deg, target.lon_deg])
    log(f"home {home.lat_deg:.7f} {home.lon_deg:.7f} {home.alt_m:.1f} m; "
        f"target {target.lat_deg:.7f} {target.lon_deg:.7f} (60 ft S, 8 ft E)")
    v.arm()
    phases["t_arm_s"] = v.sim_time_s
    v.takeoff(alt_m)
    _wait(v, lambda v: (v.altitude_rel_m or 0.0) >= alt_m - 2.0 * FT_M, 90.0, "climb to 28 ft", target)
    log(f"t={v.sim_time_s:.1f} s: at {v.altitude_rel_m / FT_M:.1f} ft; flying to the target")
    v.reposition(target.lat_deg, target.lon_deg, alt_m, yaw_deg=HEADING_DEG)
    _wait(v, lambda v: (horizontal_distance_m(v, target) or 1e9) < ARRIVAL_FT * FT_M, 90.0,
          "arrival within 20 ft of the target", target)
    log(f"t={v.sim_time_s:.1f} s: within 20 ft of the target; settling {SETTLE_S:g} s")
    t0 = v.wait_sim_s(SETTLE_S)
    log(f"t={t0:.1f} s: hovering {hover_s:g} s")
    t1 = v.wait_sim_s(hover_s)
    phases["hover_window_s"] = [t0, t1]
    log(f"t={t1:.1f} s: landing")
    v.land()
    _wait(v, lambda v: v.landed_state == 1 if v.landed_state is not None else v.armed is False, 120.0,
          "landing", target)
    phases["t_landed_s"] = v.sim_time_s
    log(f"t={v.sim_time_s:.1f} s: landed")
    return phases


def report_flight(out: Path, speedup: float = 20.0, seed: int = 1, sensors: str = "typical",
                  wind: str | None = None, hover_s: float = 60.0, connect: str | None = None,
                  start_timeout_s: float = 30.0, log=print) -> dict:
    """Run the flight (starting the simulator unless ``connect``), then write figures and summary into ``out``."""
    from . import plots
    from .testing import sitl
    from .vehicle import Vehicle
    out.mkdir(parents=True, exist_ok=True)
    tlog = out / "report-flight.tlog"
    wall0 = time.monotonic()
    phases: dict = {}
    failure: GcsError | None = None
    try:
        if connect:
            with Vehicle.connect(connect, timeout_s=start_timeout_s, tlog=tlog) as v:
                fly_report_flight(v, hover_s, log, phases)
        else:
            with sitl(speedup=speedup, seed=seed, sensors=sensors, wind=wind, tlog=tlog,
                      start_timeout_s=start_timeout_s, lockstep_s=LOCKSTEP_S if speedup == 0 else None) as v:
                fly_report_flight(v, hover_s, log, phases)
    except NoVehicle:
        raise
    except GcsError as e:        # the flight failed: still draw what was flown, then report the failure
        failure = e
    wall_s = time.monotonic() - wall0
    flight = plots.read_tlog(tlog)
    if "target" not in phases:
        home = flight.home or Home(0.0, 0.0, 0.0)
        t = target_from_home(home)
        phases = {"home": [home.lat_deg, home.lon_deg, home.alt_m], "target": [t.lat_deg, t.lon_deg],
                  "hover_window_s": None}
    target = Home(phases["target"][0], phases["target"][1], phases["home"][2])
    window = tuple(phases["hover_window_s"]) if phases.get("hover_window_s") else None
    figs = plots.plot_flight(flight, out, target=target, alt_desired_ft=ALT_FT, circle_ft=CIRCLE_FT, window=window)
    summary = plots.summarize(flight, target=target, window=window, alt_desired_m=ALT_FT * FT_M)
    summary.update({"result": "ok" if failure is None else f"failed: {failure}",
                    "wall_s": round(wall_s, 2), "speedup": speedup if not connect else None, "seed": seed,
                    "sensors": sensors, "wind": wind, "phases": phases,
                    "figures": [p.name for p in figs], "tlog": tlog.name})
    paths = plots.write_summary(summary, out)
    log(paths[1].read_text().rstrip())
    if failure is not None:
        raise failure
    return summary


def build_parser(prog: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description="headless demonstrations")
    sub = p.add_subparsers(dest="demo", metavar="DEMO", required=True)
    sp = sub.add_parser("report-flight", help="the report's 30 ft hover flight test, with Figs. 21-24 and a summary",
                        description=__doc__.split("\n\n")[1])
    sp.add_argument("--out", required=True, metavar="DIR", help="where the tlog, figures and summary go")
    sp.add_argument("--speedup", type=float, default=20.0,
                    help="lockstep speed-up of the simulator (default 20; 0 = as fast as possible, paced by "
                         "the script)")
    sp.add_argument("--seed", type=int, default=1, help="simulator seed (default 1)")
    sp.add_argument("--sensors", default="typical", choices=["ideal", "typical", "report"],
                    help="sensor noise profile (default typical)")
    sp.add_argument("--wind", default=None, metavar="SPEED_M_S,FROM_DEG[,GUST_M_S]", help="wind (default calm)")
    sp.add_argument("--hover-s", type=float, default=60.0, help="simulated seconds of hover (default 60)")
    sp.add_argument("--start-timeout", type=float, default=30.0, metavar="S",
                    help="wall seconds to wait for the simulator's first HEARTBEAT (default 30)")
    sp.add_argument("--connect", default=None, metavar="URL",
                    help="fly a vehicle that is already running instead of starting one")
    return p


def main(argv: list[str] | None = None, prog: str = "minirotor demo") -> int:
    try:
        a = build_parser(prog).parse_args(argv)
    except SystemExit as e:
        return int(e.code or 0)
    try:
        report_flight(Path(a.out), speedup=a.speedup, seed=a.seed, sensors=a.sensors, wind=a.wind,
                      hover_s=a.hover_s, connect=a.connect, start_timeout_s=a.start_timeout)
    except (NoVehicle, Timeout) as e:
        first, _, rest = str(e).partition("\n")
        print(f"{prog}: error: {first}", file=sys.stderr)
        if rest:                                   # the simulator's last output, when it failed to start
            print("last output of the simulator:\n" + rest, file=sys.stderr)
        return 3
    except GcsError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
