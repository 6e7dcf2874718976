"""Test support: the real Vehicle flying the plant model in-process, with the HIL latency.

No sockets: the plant's samples go straight into ``Vehicle.on_sensor`` and the
commands come back ``link.hil.DEFAULT_LATENCY_SAMPLES`` samples later, as the
lockstep link delivers them.  Every command is kept (``commands``) so a test can
assert on all of them.  :func:`report_flight` flies the report's flight test
(Sec. VI.F) this way; ``python -m tests.vehicle.flight [seed]`` prints its figures.
"""
import math

import numpy as np

from autopilot.services.vehicle_edge import VehicleEdge
from autopilot.vehicle_types import FlightMode, Outcome
from link import geo, hil
from link.units import FT_M
from plant.model import Helicopter

RATE = 120


class Flight:
    """``Flight(workdir)``: the vehicle on the ground at home; ``run(seconds)``, ``take_off()`` (to AUTO.LOITER
    at MIS_TAKEOFF_ALT, then 5 s of hover); ``gps = False`` cuts the fixes, ``corrupt = True`` makes every
    IMU sample NaN.  A plant crash fails the test at once.  ``v`` is the core vehicle, ``edge`` the services'
    view of it."""

    def __init__(self, tmp_path, seed=3, sensors="typical", wind=None, on_step=None):
        self.edge = VehicleEdge.in_work_dir(tmp_path, rate_hz=RATE)    # the services' view (MAVLink codes)
        self.v = self.edge.vehicle
        self.h = Helicopter(sensors=sensors, seed=seed, rate_hz=RATE, **({"wind": wind} if wind else {}))
        self.on_step = on_step             # called after every sample with (flight, command, truth)
        self.h.reset_on_ground()
        self.queue = [hil.INITIAL_COMMAND] * hil.DEFAULT_LATENCY_SAMPLES
        self.gps = True
        self.corrupt = False
        self.commands = []

    def run(self, seconds):
        for _ in range(int(seconds * RATE)):
            s, g, truth = self.h.step(self.queue.pop(0))
            if g is not None and self.gps:
                self.v.on_gps(g)
            if self.corrupt:
                s = hil.SensorSample(s.t_us, (math.nan,) * 3, (math.nan,) * 3, (math.nan,) * 3, s.abs_pressure_hpa,
                                     s.diff_pressure_hpa, s.pressure_alt_m, s.temperature_c, s.fields_updated)
            cmd = self.v.on_sensor(s)
            self.commands.append(cmd)
            self.queue.append(cmd)
            self.truth = truth
            if self.on_step is not None:
                self.on_step(self, cmd, truth)
            assert not self.h.crashed, self.h.crash_reason

    def texts(self):
        return [t for _, t in self.v.texts]

    def outputs_finite(self) -> bool:
        """Every command so far had finite servo and throttle values."""
        return all(math.isfinite(x) for c in self.commands for x in (*c.swash, c.tail, c.throttle))

    def take_off(self):
        self.run(6.0)
        assert self.v.prearm_failure() is None
        assert self.v.arm(False)[0] == Outcome.ACCEPTED
        assert self.v.takeoff(None)[0] == Outcome.ACCEPTED
        for _ in range(60 * 12):
            self.run(1 / 12)
            if self.v.guidance.mode == FlightMode.AUTO_LOITER:
                break
        assert self.v.guidance.mode == FlightMode.AUTO_LOITER
        self.run(5.0)




def report_flight(tmp_path, seed: int = 1, arm_at_s: float = 5.0, heading_deg: float = -142.0,
                  hover_s: float = 60.0, settle_s: float = 20.0, params: dict | None = None,
                  est_type: int | None = None, sensors: str = "report", wind=(3.0, 270.0, 1.0)):
    """The report's flight test through the real Vehicle (estimator, INS, guidance, scheduler), from the
    ground: arm at ``arm_at_s``, take off to 30 ft over home, reposition 60 ft S / 8 ft E at ``heading_deg``.

    Returns ``(h95_m, alt_max_m, tilt_max_deg)`` (truth) over ``hover_s`` after ``settle_s``.
    """
    tn, te, alt = -60 * FT_M, 8 * FT_M, 30 * FT_M
    rec = []

    def record(f, cmd, tr):
        st = f.h.state
        rec.append((math.hypot(st[0] - tn, st[1] - te), -st[2] - alt,
                    max(abs(tr.euler_rad[0]), abs(tr.euler_rad[1]))))

    f = Flight(tmp_path, seed=seed, sensors=sensors, wind=wind, on_step=record)
    v = f.v
    for k, x in (params or {}).items():
        assert v.params.set(k, x)[1] is None, k
    if est_type is not None:
        v.params.set("EST_TYPE", est_type)
    f.run(arm_at_s)
    assert v.arm(False)[0] == Outcome.ACCEPTED and v.takeoff(None)[0] == Outcome.ACCEPTED
    while v.guidance.mode == FlightMode.AUTO_TAKEOFF and len(rec) < 120 * RATE:
        f.run(1 / 12)
    home = geo.DEFAULT_HOME
    lat, lon, _ = geo.ned_to_geodetic(tn, te, 0.0, home[0], home[1], home[2])
    assert v.reposition(lat, lon, v.origin[2] + alt, math.radians(heading_deg), None, True)[0] == Outcome.ACCEPTED
    i0 = len(rec)
    f.run(settle_s + hover_s)
    a = np.array(rec[i0 + int(round(RATE * settle_s)):])
    return float(np.percentile(a[:, 0], 95)), float(np.abs(a[:, 1]).max()), float(np.degrees(a[:, 2].max()))


if __name__ == "__main__":
    import sys
    import tempfile
    print(report_flight(tempfile.mkdtemp(), seed=int(sys.argv[1]) if len(sys.argv) > 1 else 1))
