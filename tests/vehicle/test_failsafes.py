"""The vehicle's failsafes, in-process: the real Vehicle flying the plant model with the HIL latency.

No sockets: the plant's samples go straight into ``Vehicle.on_sensor`` and
the commands come back two samples later, as the lockstep link delivers them.
"""
import math

import pytest

from autopilot.vehicle_types import Calibration, FlightMode as Mode, Outcome
from link import hil
from plant.model import Helicopter
from tests.vehicle.flight import RATE, Flight

ACCEPTED, FAILED, IN_PROGRESS = Outcome.ACCEPTED, Outcome.FAILED, Outcome.IN_PROGRESS


def test_gps_lost_in_hover_holds_level_and_lands(tmp_path):
    f = Flight(tmp_path)
    f.take_off()
    f.gps = False
    f.run(3.0)
    assert any("GPS lost" in t for t in f.texts())
    assert f.v.guidance.mode == Mode.AUTO_LAND
    for _ in range(60):
        f.run(1.0)
        if not f.v.armed:
            break
    assert not f.v.armed and any("landed" in t for t in f.texts())
    assert f.h.on_ground and not f.h.crashed


def test_invalid_estimator_is_announced_and_the_outputs_stay_finite(tmp_path):
    f = Flight(tmp_path)
    f.take_off()
    f.corrupt = True                  # NaN gyro, accelerometer and magnetometer from now on
    f.commands.clear()
    f.run(1.5)
    assert any("estimator invalid" in t for t in f.texts())
    assert f.v.guidance.mode == Mode.AUTO_LAND
    assert not f.edge.snapshot().estimator_ok
    for c in f.commands:
        assert all(math.isfinite(x) for x in (*c.swash, c.tail, c.throttle))


def test_plant_link_back_after_a_loss_in_flight_lands(tmp_path):
    f = Flight(tmp_path)
    f.take_off()
    f.v.on_plant_link(False)
    f.v.on_plant_link(True)
    assert any("plant link back: landing" in t for t in f.texts())
    assert f.v.guidance.mode == Mode.AUTO_LAND


def test_arming_is_refused_with_the_reason(tmp_path):
    f = Flight(tmp_path)
    f.run(0.5)                        # no GPS fix and the estimator still aligning
    result, reason = f.v.arm(False)
    assert result != ACCEPTED and reason.startswith("arming denied:")
    f.run(6.0)
    assert f.v.arm(False)[0] == ACCEPTED


def test_disarm_is_refused_in_the_air_unless_forced(tmp_path):
    f = Flight(tmp_path)
    f.take_off()
    assert f.v.disarm(False)[0] != ACCEPTED
    assert f.v.armed


def test_gyro_bias_is_measured_at_start_standing_still(tmp_path):
    f = Flight(tmp_path)
    f.h = Helicopter(sensors="report", seed=5, rate_hz=RATE)       # 0.25 deg/s bias, 0.25 deg/s noise
    f.h.reset_on_ground()
    f.run(3.0)
    assert any(t.startswith("gyro calibrated") for t in f.texts())
    # what the gyro reads standing still: its bias plus its g-sensitivity to the 1 g of rest (0, 0, -g)
    rest = (0.0, 0.0, -f.h.imu.prof.gyro_g_sens_rad_s_per_m_s2 * 9.80665)
    for got, bias, g in zip(f.v.calibration.gyro_ofs, f.h.imu.gyro_bias, rest):
        assert got == pytest.approx(bias + g, abs=math.radians(0.03))


def test_gyro_calibration_needs_a_still_vehicle_and_a_disarmed_one(tmp_path):
    f = Flight(tmp_path)
    f.run(3.0)
    before = f.v.calibration.gyro_ofs
    assert f.v.calibrate(Calibration.GYRO)[0] == IN_PROGRESS
    assert f.v.prearm_failure() == "gyro calibration running"
    for k in range(3 * RATE):                        # somebody turns it over in the hand: 20 deg/s swings
        s = hil.SensorSample(k * 8333, (0.0, 0.0, -9.8), (0.35 * math.sin(k / 10), 0.0, 0.0), (0.2, 0.0, 0.4),
                             1013.0, 0.0, 0.0, 15.0, 0)
        if f.v.calibration.gyro is not None:
            f.v.calibration.step(s)
    assert any("gyro calibration failed: the vehicle moved" in t for t in f.texts())
    assert f.v.completed == [(Calibration.GYRO, FAILED)]     # the final COMMAND_ACK
    assert f.v.calibration.gyro_ofs == before
    assert "gyro calibration failed" in f.v.arm(False)[1]
    f.v.completed.clear()
    assert f.v.calibrate(Calibration.GYRO)[0] == IN_PROGRESS   # again, standing still
    f.run(2.5)
    assert f.v.completed == [(Calibration.GYRO, ACCEPTED)]
    f.take_off()
    assert f.v.calibrate(Calibration.GYRO)[0] != ACCEPTED   # not in the air
