"""A fixed closed-loop flight of the autopilot, recorded once as the reference for its fast paths.

    python tests/vehicle/reference_run.py      # rewrite tests/vehicle/data/reference_run.json

The run: the real plant (report sensors, wind 3 m/s from 270 deg, gusts) behind
its lockstep HIL server and the real Vehicle with the ground-station services
and three links, in one process, the MAVLink bytes handed across in memory (as
benchmarks/sitl_stages.py's compute floor).  The vehicle calibrates and aligns
on the ground, arms as soon as it may, takes off to 30 ft, and at 30 s is sent
(DO_REPOSITION) 22 m north-east and 12 m up.  Kept, per simulated second: a
digest of every byte the autopilot sent (HIL_ACTUATOR_CONTROLS to the plant,
every telemetry frame on every link, every event), and at the end the
helicopter's true state.  tests/vehicle/test_vehicle_reference.py flies it with the
code of the day and compares: a change meant to be a speed-up only must give
the same bytes.  Rewrite the file only when the autopilot's behaviour changes on
purpose (a gain, a parameter default, a message; say so in the commit), never to
make a speed change pass.
"""
from __future__ import annotations

import hashlib
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(__file__).resolve().parent / "data" / "reference_run.json"
SIM_S = 40
REPOSITION_S = 30
SEED = 1


def run(sim_s: int = SIM_S) -> dict:
    """The run's record: per-second digests of the autopilot's output bytes, the final truth, a few checks."""
    from autopilot.services.router import GroundServices
    from autopilot.services.vehicle_edge import VehicleEdge
    from link import hil
    from link.hil_codec import HIL_GPS, HIL_SENSOR, SIM_STATE, HilCodec
    from link.mavlink import new_codec
    from link.units import FT_M
    from plant.lockstep import HilServer
    from plant.model import Helicopter

    rate = hil.DEFAULT_RATE_HZ
    heli = Helicopter(sensors="report", seed=SEED, wind=(3.0, 270.0, 1.0), rate_hz=rate)
    server = HilServer(heli, new_codec(1, 25))
    rec: dict = {"digests": [], "armed_s": None}
    with tempfile.TemporaryDirectory() as wd:
        edge = VehicleEdge.in_work_dir(wd, rate_hz=rate)
        v = edge.vehicle
        svc = GroundServices(edge, system_id=1, work_dir=wd, params=v.params)
        for link in ("gcs", "api", "tcp"):
            svc.add_link(link)
        rx = HilCodec(new_codec(1, 1))
        replies: list[bytes] = []
        digest = hashlib.sha256()
        for k in range(int(sim_s * rate)):
            while not server.can_step():
                server.on_datagram(replies.pop(0))
            for kind, m in rx.parse(server.step())[0]:
                if kind == HIL_SENSOR:
                    replies.append(rx.actuators(v.on_sensor(m, None)))     # no timer: no overrun counts
                    digest.update(replies[-1])
                    if v.report_due and not svc.idle(m.t_us):              # as autopilot.process does
                        snap, light = edge.tick_snapshot(svc.streams, m.t_us)
                        for o in svc.tick(m.t_us, snap, attitude_only=light):
                            digest.update(svc.encode(o))
                    if v.has_events():
                        for o in edge.drain_events(svc):
                            digest.update(svc.encode(o))
                elif kind == HIL_GPS:
                    v.on_gps(m)
                elif kind == SIM_STATE:
                    v.on_truth(m)
            if rec["armed_s"] is None and v.prearm_failure() is None:
                rec["armed_s"] = k / rate
                edge.arm(False)
                edge.takeoff(edge.snapshot().home_alt_amsl_m + 30 * FT_M)
            if k == REPOSITION_S * rate:
                s = edge.snapshot()
                edge.reposition(s.home_lat_deg + 2e-4, s.home_lon_deg + 2e-4, s.home_alt_amsl_m + 12.0, None, None,
                                True)
            if (k + 1) % rate == 0:
                rec["digests"].append(digest.hexdigest())
                digest = hashlib.sha256()
        rec["truth"] = [heli.t_us, *heli.s]
        rec["mode"] = v.guidance.mode.name
        rec["pos_ne_m"] = list(v.nav.ins.pos_ne)
        rec["alt_m"] = v.alt_m
    return rec


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    DATA.parent.mkdir(exist_ok=True)
    DATA.write_text(json.dumps(run(), indent=1) + "\n")
    print(f"wrote {DATA}")
