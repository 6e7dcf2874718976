"""The report's flight test (Sec. VI.F) and a take-off, flown by the real Vehicle in-process
(tests/vehicle/flight.py: plant model, HIL latency of 2 samples, sensors "report", wind 3 m/s from
270 deg with 1 m/s gusts).  Truth figures over 60 s of hover after a 20 s approach from the ground:
95 % horizontal error <= 1.5 m, altitude within 1.0 m of 30 ft, tilt <= 15 deg.  The truth error
includes the receiver's own position walk, which no filter sees (docs/control.md)."""
import math

import numpy as np

from autopilot.vehicle_types import FlightMode, Outcome
from link.units import FT_M
from tests.vehicle.flight import RATE, Flight, report_flight


def test_report_flight_test_with_the_reports_estimator_no_limit_cycle():
    # seed 1 arming at 5 s: on the raw GPS (0.3-0.5 s late velocity) with the old gains the position
    # loop fell into a +-20 deg limit cycle (95 % error 5.6 m, 28 deg); with the INS it holds
    h95, alt, tilt = report_flight_in_tmp(seed=1, arm_at_s=5.0)
    assert h95 <= 1.5 and alt <= 1.0 and tilt <= 15.0, (h95, alt, tilt)


def test_report_flight_test_with_the_mekf():
    h95, alt, tilt = report_flight_in_tmp(seed=2, arm_at_s=6.0, est_type=6)
    assert h95 <= 1.5 and alt <= 1.0 and tilt <= 15.0, (h95, alt, tilt)


def test_approach_from_another_heading_is_stable():
    h95, alt, tilt = report_flight_in_tmp(seed=2, arm_at_s=6.0, heading_deg=90.0)
    assert h95 <= 1.5 and alt <= 1.0 and tilt <= 15.0, (h95, alt, tilt)


def report_flight_in_tmp(**kw):
    import tempfile
    return report_flight(tempfile.mkdtemp(prefix="minirotor-flight-"), **kw)


def test_takeoff_spools_up_then_climbs_to_30_ft(tmp_path):
    rows = []

    def record(f, cmd, tr):
        o = f.v.output
        rows.append((f.v.t_us * 1e-6, -f.h.state[2], cmd.throttle, bool(o and o.spooled), f.h.rotor_rpm))

    f = Flight(tmp_path, seed=2, sensors="report", wind=(3.0, 270.0, 1.0), on_step=record)
    f.run(6.0)
    h0 = -f.h.state[2]                                       # CG height at rest
    assert f.v.arm(False)[0] == Outcome.ACCEPTED and f.v.takeoff(None)[0] == Outcome.ACCEPTED
    t_arm = f.v.t_us * 1e-6
    f.run(30.0)
    a = np.array(rows, dtype=float)
    t, h, thr, spooled, rpm = a[:, 0], a[:, 1] - h0, a[:, 2], a[:, 3], a[:, 4]
    k = int(np.argmax(spooled > 0))
    assert spooled[k] and t[k] > t_arm
    assert np.all(h[:k] < 0.05)                              # no lift-off before the rotor is at speed
    assert rpm[k] > 1700
    assert np.all(np.diff(thr) >= -1e-12)                    # a ramp, never a step down
    late = t > t_arm + 25.0
    assert late.sum() >= 4 * RATE and np.all(np.abs(h[late] - 30 * FT_M) < 1.0), np.abs(h[late] - 30 * FT_M).max()
    assert f.v.guidance.mode == FlightMode.AUTO_LOITER and math.isfinite(f.v.alt_m)
