"""Hard-iron fit (autopilot.estimation.mag_calibration) on synthetic samples with noise."""
import math

import numpy as np
import pytest

from autopilot.estimation.mag_calibration import MagSampleBuffer, fit_hard_iron
from autopilot.estimation.rotations import euler_to_dcm
from link import geo

HARD_IRON = np.array([0.06, -0.04, 0.09])          # a large offset (three times the typical profile's), gauss
B_NED = geo.magnetic_field_ned_nt(*geo.DEFAULT_HOME[:3]) * 1e-5    # nT -> gauss
B = float(np.linalg.norm(B_NED))
NOISE = 0.005 * B                                   # the typical profile's 0.5 % per axis


def samples(eulers, seed=1, noise=NOISE, offset=HARD_IRON):
    rng = np.random.default_rng(seed)
    T = euler_to_dcm(np.asarray(eulers, float))     # (N, 3, 3): NED -> body
    return T @ B_NED + offset + noise * rng.standard_normal((len(eulers), 3))


def test_full_sphere_uses_the_4_parameter_fit():
    rng = np.random.default_rng(2)
    n = 400
    eul = np.column_stack([rng.uniform(-math.pi, math.pi, n), rng.uniform(-1.4, 1.4, n),
                           rng.uniform(-math.pi, math.pi, n)])
    r = fit_hard_iron(samples(eul), B)
    assert r.ok, r.reason
    assert r.method == "sphere"
    assert np.linalg.norm(np.subtract(r.offset, HARD_IRON)) < 0.003
    assert abs(r.radius - B) < 0.003
    assert r.coverage.three_d and r.coverage.cond < 100
    # without the field magnitude too
    assert fit_hard_iron(samples(eul), None).ok


@pytest.mark.parametrize("tilt_deg", [7.0, 0.0])
def test_yaw_only_circle_at_a_tilt_uses_the_known_field(tilt_deg):
    n = 480                                          # 400 deg of spin, like the hover calibration
    yaw = np.radians(np.linspace(0.0, 400.0, n)) - 2.5
    roll, pitch = math.radians(tilt_deg) * 0.6, math.radians(tilt_deg) * 0.8
    eul = np.column_stack([np.full(n, roll), np.full(n, pitch), yaw])
    m = samples(eul, seed=3)
    assert fit_hard_iron(m, None).ok is False         # one axis and no field magnitude: refused
    r = fit_hard_iron(m, B)
    assert r.ok, r.reason
    assert r.method == "circle"
    assert not r.coverage.three_d
    assert r.coverage.yaw_span_rad > math.radians(355)
    err = np.linalg.norm(np.subtract(r.offset, HARD_IRON))
    assert err < 0.003, (r.offset, err)
    assert r.rms_residual < 2 * NOISE
    # the circle's axis is the body-frame vertical (T_IB applied to NED down)
    down_b = euler_to_dcm(np.array([roll, pitch, 0.0])) @ [0.0, 0.0, 1.0]
    assert abs(abs(np.dot(r.coverage.axis, down_b)) - 1.0) < 1e-3


def test_circle_chooses_the_small_of_the_two_mirror_solutions():
    n = 300
    eul = np.column_stack([np.zeros(n), np.full(n, math.radians(7)), np.linspace(0, 2 * math.pi, n)])
    r = fit_hard_iron(samples(eul, noise=0.0), B)
    assert r.ok and np.allclose(r.offset, HARD_IRON, atol=1e-6)
    # the mirror solution is about two field magnitudes away; never chosen
    assert np.linalg.norm(r.offset) < 0.2


def test_yaw_span_too_small_is_refused_with_a_reason():
    n = 200
    eul = np.column_stack([np.zeros(n), np.zeros(n), np.radians(np.linspace(0.0, 120.0, n))])
    r = fit_hard_iron(samples(eul), B)
    assert not r.ok
    assert "rotate" in r.reason and "360" in r.reason
    assert r.coverage.yaw_span_rad < math.radians(300)


def test_no_rotation_and_too_few_samples_are_refused():
    eul = np.zeros((100, 3))
    r = fit_hard_iron(samples(eul), B)
    assert not r.ok and "rotate" in r.reason
    r = fit_hard_iron(samples(np.zeros((5, 3))), B)
    assert not r.ok and "samples" in r.reason


def test_inconsistent_samples_are_refused():
    n = 400
    eul = np.column_stack([np.zeros(n), np.zeros(n), np.linspace(0, 2 * math.pi, n)])
    r = fit_hard_iron(samples(eul, noise=0.15 * B), B)
    assert not r.ok and "inconsistent" in r.reason


def test_sample_buffer_decimates_and_fits():
    buf = MagSampleBuffer(min_interval_us=25_000)
    n = 120 * 14                                      # 14 s at 120 Hz, 30 deg/s
    eul = np.column_stack([np.zeros(n), np.full(n, 0.05), np.radians(np.arange(n) * 30.0 / 120.0)])
    m = samples(eul, seed=5)
    for i, v in enumerate(m):
        buf.add(int(i * 1e6 / 120), v)
    assert 14 * 40 - 5 <= len(buf) <= 14 * 40 + 5
    assert not buf.add(10**12, (math.nan, 0.0, 0.0))
    r = buf.fit(B)
    assert r.ok and np.linalg.norm(np.subtract(r.offset, HARD_IRON)) < 0.003


# ---- the vehicle's calibration on the ground (in-process Vehicle, synthetic HIL samples) ----------------

def _vehicle(tmp_path):
    from autopilot.services.vehicle_edge import VehicleEdge
    from link import hil
    v = VehicleEdge.in_work_dir(tmp_path).vehicle
    lat, lon, alt, _ = geo.DEFAULT_HOME
    v.on_gps(hil.GpsSample(0, 3, lat, lon, alt, 0.5, 1.0, (0.0, 0.0, 0.0), 10))
    return v


def _turn(v, t0_us, seconds, yaw_rate_deg_s, yaw0=-2.5, tilt_deg=2.0, seed=7):
    """Feed the vehicle ``seconds`` of 120 Hz samples turning about the vertical (a turntable)."""
    from link import hil
    rng = np.random.default_rng(seed)
    n = int(seconds * 120)
    t = t0_us + (np.arange(n) * 1e6 / 120).astype(int)
    yaw = np.radians(yaw_rate_deg_s) * (t - t0_us) * 1e-6 + yaw0
    eul = np.column_stack([np.full(n, math.radians(tilt_deg)), np.zeros(n), yaw])
    T = euler_to_dcm(eul)
    mag = T @ B_NED + HARD_IRON + NOISE * rng.standard_normal((n, 3))
    acc = T @ [0.0, 0.0, -9.80665]
    gyro = T @ [0.0, 0.0, math.radians(yaw_rate_deg_s)]
    for i in range(n):
        v.on_sensor(hil.SensorSample(int(t[i]), tuple(acc[i]), tuple(gyro[i]), tuple(mag[i]), 1013.0, 0.0,
                                     0.0, 15.0, 0))
    return int(t[-1]), float(yaw[-1])


def test_vehicle_ground_calibration_rotated_by_hand(tmp_path):
    from autopilot.services.params import ParamStore
    from autopilot.services.vehicle_edge import VehicleEdge
    from autopilot.vehicle_types import Calibration, Outcome
    v = _vehicle(tmp_path)
    t, _ = _turn(v, 1_000_000, 4.0, 0.0)
    code, text = v.calibrate(Calibration.MAG)
    assert code == Outcome.IN_PROGRESS and "rotate" in text
    assert v.calibrate(Calibration.MAG)[0] == Outcome.IN_PROGRESS     # a repeat does not restart it
    t, yaw = _turn(v, t + 8333, 16.0, 30.0)
    done = [s for _, s in v.texts if s.startswith("mag calibration done")]
    assert done, v.texts
    ofs = [v.params[n] for n in ("MAG_OFS_X", "MAG_OFS_Y", "MAG_OFS_Z")]
    assert np.linalg.norm(np.subtract(ofs, HARD_IRON)) < 0.003, ofs
    assert v.calibration.magcal is None
    t, yaw = _turn(v, t + 8333, 4.0, 0.0, yaw + math.radians(30 / 120))    # re-aligned with the corrected field
    assert v.aligned
    assert abs(math.degrees(math.remainder(v.estimate.euler_rad[2] - yaw, math.tau))) < 1.0
    stored = ParamStore.in_work_dir(tmp_path)                        # persisted
    assert np.allclose([stored[n] for n in ("MAG_OFS_X", "MAG_OFS_Y", "MAG_OFS_Z")], ofs)
    # the estimator sees the corrected field; the raw field stays in the snapshot
    raw = v.sensor.mag_b_gauss
    assert np.allclose(v.calibration.mag_corrected(raw), np.subtract(raw, ofs))
    assert VehicleEdge(v).snapshot().mag_b_gauss == raw


def test_vehicle_ground_calibration_without_rotation_fails_with_advice(tmp_path):
    from autopilot.vehicle_types import Calibration, Outcome
    v = _vehicle(tmp_path)
    t, _ = _turn(v, 1_000_000, 1.0, 0.0)
    assert v.calibrate(Calibration.MAG)[0] == Outcome.IN_PROGRESS
    _turn(v, t + 8333, 61.0, 0.0)
    failed = [s for _, s in v.texts if s.startswith("mag calibration failed")]
    assert failed and "rotate the vehicle through 360 deg" in failed[0] and "hover" in failed[0], v.texts
    assert v.calibration.magcal is None and v.params["MAG_OFS_X"] == 0.0
    v.armed = True                                                   # armed on the ground: no spin possible
    assert v.calibrate(Calibration.MAG)[0] == Outcome.DENIED
