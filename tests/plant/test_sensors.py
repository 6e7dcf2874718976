"""Sensor statistics against the configured profiles, the magnetometer against WMM, GPS timing."""
import math

import numpy as np
import pytest

from link import geo
from link.hil import INITIAL_COMMAND
from plant import dynamics as dyn
from plant.model import Helicopter
from plant.params import SENSOR_PROFILES

N = 4800      # 40 s at 120 Hz, on the ground, rotor stopped
TREX600_OM = 1800.0 * 2.0 * math.pi / 60.0


def _collect(profile, n=N, rate=120, seed=1):
    h = Helicopter(sensors=profile, seed=seed, rate_hz=rate)
    out = [h.step(INITIAL_COMMAND) for _ in range(n)]
    return h, out


@pytest.fixture(scope="module")
def report():
    return _collect("report")


def test_report_profile_levels(report):
    """Rotor stopped: the report's gyro 0.25 deg/s noise over its bias, the ADXL330 floor alone, mag 2 %."""
    h, out = report
    acc = np.array([s.accel_b_m_s2 for s, _, _ in out])
    gyr = np.array([s.gyro_b_rad_s for s, _, _ in out])
    mag = np.array([s.mag_b_gauss for s, _, _ in out])
    true_acc = np.array([t.accel_b_m_s2 for _, _, t in out])
    k = 4.0 / math.sqrt(N)                                 # 4-sigma tolerance on the estimates
    assert np.all((acc - true_acc).std(axis=0) < 0.01 * 9.80665)        # no vibration without the rotor
    np.testing.assert_allclose((acc - true_acc).mean(axis=0), h.imu.accel_bias, atol=0.005)
    sg = math.radians(0.25)
    np.testing.assert_allclose(gyr.std(axis=0), sg, rtol=0.15)           # the floor (the bias walks a little)
    g_sens = SENSOR_PROFILES["report"].gyro_g_sens_rad_s_per_m_s2 * true_acc.mean(axis=0)   # 1 g on z
    np.testing.assert_allclose(gyr.mean(axis=0), np.add(h.imu.gyro_bias, g_sens), atol=0.3 * sg)
    bmag = np.linalg.norm(h.mag_ned_gauss)
    np.testing.assert_allclose(mag.std(axis=0), 0.02 * bmag, rtol=k)


def test_report_accelerometer_in_hover_is_mostly_vibration():
    """The report's 0.30 g, in hover: rotor-locked lines over the floor."""
    h = Helicopter(sensors="report", seed=4)
    h.reset_hover(30.0)
    c = h.hover_trim()
    out = [h.step(c) for _ in range(2400)]
    err = np.array([np.subtract(s.accel_b_m_s2, t.accel_b_m_s2) for s, _, t in out])
    std = err.std(axis=0) / 9.80665
    assert np.all((0.24 < std) & (std < 0.38)), std


def test_gyro_bias_walks():
    h = Helicopter(sensors="report", seed=5)
    b0 = np.array(h.imu.gyro_bias)
    steps = []
    for _ in range(50):
        for _ in range(240):
            h.step(INITIAL_COMMAND)
        steps.append(np.array(h.imu.gyro_bias) - b0)
    d = np.array(steps)                                         # every 2 s for 100 s
    sigma = SENSOR_PROFILES["report"].gyro_bias_rw_rad_s_rts
    incr = np.diff(np.vstack([np.zeros(3), d]), axis=0) / math.sqrt(2.0)   # independent increments
    assert incr.std() == pytest.approx(sigma, rel=0.25)


def test_magnetometer_matches_wmm_plus_hard_iron():
    h, out = _collect("ideal", n=10)
    b_ned = geo.magnetic_field_ned_nt(*h.home[:3]) * 1e-5
    assert 0.3 < np.linalg.norm(b_ned) < 0.7                      # gauss, mid-latitude
    for s, _, t in out:
        T_IB = np.array(dyn.rot_body_to_ned(*t.quat)).reshape(3, 3).T
        np.testing.assert_allclose(s.mag_b_gauss, T_IB @ b_ned, atol=1e-12)
    # typical: hard iron of >= 25 % of the field and a little soft iron, motor off on the ground
    prof = SENSOR_PROFILES["typical"]
    assert np.linalg.norm(prof.mag_hard_iron_gauss) >= 0.25 * np.linalg.norm(b_ned)
    h2 = Helicopter(sensors="typical", seed=2)
    s, _, t = h2.step(INITIAL_COMMAND)
    T_IB = np.array(dyn.rot_body_to_ned(*t.quat)).reshape(3, 3).T
    xx, yy, zz, xy, xz, yz = prof.mag_soft_iron
    S = np.eye(3) + np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    off = np.array(s.mag_b_gauss) - S @ T_IB @ b_ned
    np.testing.assert_allclose(off, prof.mag_hard_iron_gauss, atol=5 * 0.005 * np.linalg.norm(b_ned))


def test_magnetometer_feels_the_motor_current():
    """report: no hard iron (calibrated on the ground), but a field proportional to the motor's load."""
    import dataclasses
    ideal_noise = dataclasses.replace(SENSOR_PROFILES["report"], mag_noise_frac=0.0, mag_soft_iron=(0.0,) * 6)
    h = Helicopter(sensors="report", seed=1)
    h.imu = type(h.imu)(ideal_noise, np.random.default_rng(0), 120.0, h.mag_ned_gauss, h.P.TR_GEAR)
    h.reset_hover(30.0)
    s, _, t = h.step(h.hover_trim())
    T_IB = np.array(dyn.rot_body_to_ned(*t.quat)).reshape(3, 3).T
    off = np.array(s.mag_b_gauss) - T_IB @ np.array(h.mag_ned_gauss)
    amps = h.q_eng * h.s[16] / h.P.BUS_V
    assert 7.0 < amps < 13.0                                   # 400-600 W on a 12S pack
    np.testing.assert_allclose(off, np.array(ideal_noise.mag_motor_gauss_per_a) * amps, rtol=0.02)
    assert 0.01 < np.linalg.norm(off) / np.linalg.norm(h.mag_ned_gauss) < 0.05


def test_ideal_sensors_are_truth():
    h, out = _collect("ideal", n=240)
    s, gps, t = out[-1]
    np.testing.assert_allclose(s.accel_b_m_s2, t.accel_b_m_s2, atol=1e-12)
    np.testing.assert_allclose(s.accel_b_m_s2, (0, 0, -9.80665), atol=1e-6)   # at rest, level
    np.testing.assert_allclose(s.gyro_b_rad_s, (0, 0, 0), atol=1e-9)
    _, p, _ = dyn.isa(t.alt_m)
    assert s.abs_pressure_hpa == pytest.approx(p / 100.0, abs=1e-9)
    assert s.pressure_alt_m == pytest.approx(t.alt_m, abs=1e-6)
    assert t.alt_m == pytest.approx(h.home[2] + 0.196, abs=0.002)
    assert s.diff_pressure_hpa == pytest.approx(0.0, abs=1e-9)
    assert s.temperature_c == pytest.approx(15.0 - 0.0065 * t.alt_m, abs=1e-6)


def test_baro_noise_and_drift(report):
    _, out = report
    alt = np.array([s.pressure_alt_m for s, _, _ in out])
    true = np.array([t.alt_m for _, _, t in out])
    err = alt - true
    white = np.diff(err) / math.sqrt(2)                      # the drift is slow: differences are the noise
    assert white.std() == pytest.approx(SENSOR_PROFILES["report"].baro_noise_m, rel=0.1)
    assert abs(err.mean()) < 3 * 0.5 + 0.1


def test_gps_rate_fix_and_error():
    h, out = _collect("typical", n=1200)                       # 10 s
    fixes = [(s.t_us, g) for s, g, _ in out if g is not None]
    assert len(fixes) == 50                                    # 5 Hz
    assert all(t == g.t_us for t, g in fixes)
    assert [g.fix_type for _, g in fixes[:4]] == [1] * 4       # no fix in the first second
    good = [g for _, g in fixes if g.fix_type == 3]
    assert len(good) >= 44 and all(g.satellites >= 6 for g in good)
    ned = np.array([geo.geodetic_to_ned(g.lat_deg, g.lon_deg, g.alt_m, *h.home[:3]) for g in good])
    assert np.all(np.abs(ned[:, :2]) < 5.0) and np.all(np.abs(ned[:, 2] + 0.196) < 7.5)
    vel = np.array([g.vel_n_m_s for g in good])
    assert vel.std() == pytest.approx(SENSOR_PROFILES["typical"].gps_vel_noise_m_s, rel=0.5)


def test_gps_latency():
    """GPS reports where the helicopter was gps_latency_s ago (free fall makes it visible)."""
    import dataclasses
    from plant.params import TREX600
    P = dataclasses.replace(TREX600, AERO=False)
    h = Helicopter(params=P, sensors="ideal", rate_hz=100)
    h.gps.delay_samples = 20
    h.gps.history = type(h.gps.history)(maxlen=21)
    h.s[2] = -1000.0
    h._update_contacts(first=True)
    for _ in range(100):
        s, g, t = h.step(INITIAL_COMMAND)
    assert g is not None
    assert g.vel_n_m_s[2] == pytest.approx(9.80665 * 0.8, abs=0.01)   # 0.2 s old


def test_noise_is_seeded():
    _, a = _collect("typical", n=50, seed=7)
    _, b = _collect("typical", n=50, seed=7)
    _, c = _collect("typical", n=50, seed=8)
    assert a == b and a != c


def test_airspeed_is_the_dynamic_pressure_along_the_nose():
    hdg = -142.0
    h = Helicopter(sensors="ideal", wind=(8.0, hdg, 0.0))        # 8 m/s on the nose
    s, _, t = h.step(INITIAL_COMMAND)
    _, _, rho = dyn.isa(t.alt_m)
    assert s.diff_pressure_hpa == pytest.approx(0.5 * rho * 64.0 / 100.0, rel=1e-2)   # the skids give a little
    tail = Helicopter(sensors="ideal", wind=(8.0, hdg + 180.0, 0.0))
    assert tail.step(INITIAL_COMMAND)[0].diff_pressure_hpa < 0           # wind from behind


def test_hover_accelerometer_lines_sit_where_sampling_theory_puts_them():
    """Each rotor line at its alias (folded at 120 Hz) with the anti-alias filter's and the average's gain;
    rotor stopped: the floor alone.  docs/img/imu_spectrum.png is this spectrum."""
    from tests.plant.imu_spectrum import band_amplitude, hover_spectrum
    f, amp, pxx, lines, _ = hover_spectrum(True)
    assert {round(ln["alias_hz"]) for ln in lines} >= {29, 59}          # 1/rev and 2/rev stay below Nyquist
    tail = next(ln for ln in lines if ln["name"] == "tail")
    assert 125 < tail["f_hz"] < 135 and 5 < tail["alias_hz"] < 15       # 4.5/rev folds to |f - 120 Hz|
    f0, amp0, pxx0, _, _ = hover_spectrum(False)
    for ln in lines:
        k, fa = ln["axis"], ln["alias_hz"]
        got = band_amplitude(f, pxx, k, fa)
        assert got == pytest.approx(ln["amp_m_s2"], rel=0.3), ln
        near = np.abs(f - fa) <= 1.5
        assert amp[near, k].max() > 20 * np.median(amp0[:, k]), ln          # a line, well over the floor
        assert band_amplitude(f0, pxx0, k, fa) < 0.05 * ln["amp_m_s2"]     # rotor stopped: no line
    # with the rotor stopped the spectrum is flat: no bin stands out of the floor
    for k in range(3):
        assert amp0[:, k].max() < 4 * np.median(amp0[:, k])


def test_imu_equals_explicit_1khz_sampling_through_its_filter():
    """plant.imu's closed form = sub-samples at 1080 Hz, scipy's lfilter with the RC pole, block means."""
    import dataclasses
    from scipy import signal
    from plant.imu import InertialSensors
    prof = dataclasses.replace(SENSOR_PROFILES["report"], accel_nd_m_s2_rthz=0.0, gyro_nd_rad_s_rthz=0.0,
                               accel_bias_m_s2=0.0, gyro_bias_rad_s=0.0, gyro_bias_rw_rad_s_rts=0.0)
    imu = InertialSensors(prof, np.random.default_rng(0), 120.0, 4.5)
    n, fs = imu.n, imu.fs
    assert n == 9 and fs == 1080.0
    om = 184.0                                        # rad/s, held
    k = np.arange(1, 241)
    f_b = np.column_stack([0.3 * np.sin(2 * k / 120), 0.1 * k / 120, -9.8 + 0.2 * np.cos(5 * k / 120)])
    w_b = np.column_stack([0.2 * np.sin(3 * k / 120), 0.05 * np.ones_like(k), 0.1 * np.cos(k / 120)])
    psi = (om * k / 120) % (4 * np.pi)
    got = np.array([np.r_[imu.sample(tuple(f_b[i]), tuple(w_b[i]), psi[i], om / TREX600_OM)] for i in range(len(k))])
    # the reference: explicit sub-samples (truth interpolated from the previous sample), vibration, filter, means
    tj = np.arange(1, n * len(k) + 1) / fs
    ks = (np.arange(n * len(k)) // n)
    fr = ((np.arange(n * len(k)) % n) + 1) / n
    prev = lambda a: np.vstack([a[:1], a[:-1]])                                        # noqa: E731
    truth = np.hstack([f_b, w_b])
    u = prev(truth)[ks] + (truth - prev(truth))[ks] * fr[:, None]
    ang = om * tj
    v1, v2, vt, vg = prof.vib_1rev_m_s2, prof.vib_2rev_m_s2, prof.vib_tail_m_s2, prof.vib_gyro_rad_s
    s2 = (om / TREX600_OM) ** 2
    acc_v = s2 * np.column_stack([v1 * np.cos(ang) + 0.3 * v2 * np.cos(2 * ang),
                                  v1 * np.sin(ang) + 0.3 * v2 * np.cos(2 * ang) + vt * np.sin(4.5 * ang),
                                  v2 * np.sin(2 * ang) + 0.4 * vt * np.cos(4.5 * ang)])
    gyr_v = s2 * np.column_stack([vg * np.sin(ang), vg * np.cos(ang), vg * np.cos(4.5 * ang)])
    u[:, :3] += acc_v
    u[:, 3:] += gyr_v + prof.gyro_g_sens_rad_s_per_m_s2 * u[:, :3]
    b, a = signal.butter(prof.imu_lpf_order, prof.imu_lpf_hz, fs=fs)
    y = signal.lfilter(b, a, u, axis=0)
    ref = y.reshape(len(k), n, 6).mean(axis=1)
    np.testing.assert_allclose(got, ref, atol=2e-4 * np.abs(ref).max())


@pytest.mark.parametrize("order,corner", [(1, 50.0), (2, 100.0)])
def test_anti_alias_filter_is_scipys_butterworth(order, corner):
    from scipy import signal
    from plant.imu import butter_lowpass
    b, a = butter_lowpass(order, corner, 1080.0)
    rb, ra = signal.butter(order, corner, fs=1080.0)
    np.testing.assert_allclose(b, rb, rtol=1e-12)
    np.testing.assert_allclose(a, ra, rtol=1e-12, atol=1e-15)
