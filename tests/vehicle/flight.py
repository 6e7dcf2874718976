"""Test support: the real Vehicle flying the plant model in-process, with the HIL latency.

No sockets: the plant's samples go straight into ``Vehicle.on_sensor`` and the
commands come back ``link.hil.DEFAULT_LATENCY_SAMPLES`` samples later, as the
lockstep link delivers them.  Every command is kept (``commands``) so a test can
assert on all of them.
"""
import math

from autopilot.services.vehicle_edge import VehicleEdge
from autopilot.vehicle_types import FlightMode, Outcome
from link import hil
from plant.model import Helicopter

RATE = 120


class Flight:
    """``Flight(workdir)``: the vehicle on the ground at home; ``run(seconds)``, ``take_off()`` (to AUTO.LOITER
    at MIS_TAKEOFF_ALT, then 5 s of hover); ``gps = False`` cuts the fixes, ``corrupt = True`` makes every
    IMU sample NaN.  A plant crash fails the test at once.  ``v`` is the core vehicle, ``edge`` the services'
    view of it."""

    def __init__(self, tmp_path, seed=3):
        self.edge = VehicleEdge.in_work_dir(tmp_path, rate_hz=RATE)    # the services' view (MAVLink codes)
        self.v = self.edge.vehicle
        self.h = Helicopter(sensors="typical", seed=seed, rate_hz=RATE)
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


