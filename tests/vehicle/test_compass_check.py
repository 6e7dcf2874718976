"""The compass check at arming (EST_MAG_CHECK, autopilot/vehicle_attitude.py): an uncalibrated hard iron
makes the vehicle fly the MEKF with body-field states, which learns it; a calibrated compass flies EST_TYPE."""
import math

import pytest

from autopilot.estimation import EST_TYPE
from autopilot.vehicle_types import FlightMode, Outcome
from link import geo
from plant.model import Helicopter
from plant.params import SENSOR_PROFILES

from flight import RATE, Flight

HARD_IRON = SENSOR_PROFILES["typical"].mag_hard_iron_gauss


def _yaw_err_deg(f):
    return math.degrees(math.remainder(f.v.estimate.euler_rad[2] - f.truth.euler_rad[2], math.tau))


def _arm(f):
    f.run(6.0)
    assert f.v.prearm_failure() is None
    assert f.v.arm(False)[0] == Outcome.ACCEPTED


def test_uncalibrated_compass_flies_the_mekf_and_learns_the_offset(tmp_path):
    f = Flight(tmp_path, seed=4, sensors="typical")
    f.h = Helicopter(sensors="typical", seed=4, rate_hz=RATE, home=(*geo.DEFAULT_HOME[:3], -90.0))
    f.h.reset_on_ground()                 # at -90 deg the hard iron turns the compass by 28 deg
    v = f.v
    _arm(f)
    assert abs(_yaw_err_deg(f)) > 15.0
    assert v.att.field_ratio > 1.05 and v.att.compass_fallback
    assert v.att.est_type == EST_TYPE.MEKF and int(v.p["EST_TYPE"]) == EST_TYPE.GYRO_TILT_COMPASS
    assert any("compass not calibrated" in t and "PREFLIGHT_CALIBRATION" in t for t in f.texts())
    assert v.takeoff(None)[0] == Outcome.ACCEPTED
    while v.guidance.mode == FlightMode.AUTO_TAKEOFF:
        f.run(1 / 12)
    h = geo.DEFAULT_HOME
    lat, lon, _ = geo.ned_to_geodetic(15.0, 15.0, 0.0, h[0], h[1], h[2])
    assert v.reposition(lat, lon, v.origin[2] + 9.0, None, None, True)[0] == Outcome.ACCEPTED
    f.run(40.0)
    ofs = [c * v.att._field_ref for c in v.att.estimator.state.ofs]
    assert max(abs(a - b) for a, b in zip(ofs, HARD_IRON)) < 0.02          # learned within 4 % of |B|
    assert abs(_yaw_err_deg(f)) < 5.0


@pytest.mark.parametrize("sensors, ofs", [("typical", HARD_IRON), ("report", (0.0, 0.0, 0.0))])
def test_calibrated_compass_flies_est_type(tmp_path, sensors, ofs):
    f = Flight(tmp_path, seed=4, sensors=sensors)
    v = f.v
    for name, x in zip(("MAG_OFS_X", "MAG_OFS_Y", "MAG_OFS_Z"), ofs):
        v.params.set(name, x)
    _arm(f)
    assert abs(v.att.field_ratio - 1.0) < 0.03 and not v.att.compass_fallback
    assert v.att.est_type == EST_TYPE.GYRO_TILT_COMPASS
    assert not any("compass" in t for t in f.texts())
