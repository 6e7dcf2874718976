"""The Estimator contract: every EST_TYPE converges, rejects bad samples, resets; the MEKF's figures."""
import math

import numpy as np
import pytest

from autopilot.estimation import EST_TYPE, AttitudeEstimate, make_estimator
from autopilot.estimation.mekf import mekf_step
from autopilot.estimation.rotations import euler_to_quat, quat_to_dcm

from _est_helpers import DECL, MAG_I, same_attitude


def _feed(est, log, k0=0, k1=None, gps=True):
    t_us = np.round(log["t_s"] * 1e6).astype(int)
    j, out = 0, None
    gt = np.round(log["gps_t_s"] * 1e6).astype(int) if (gps and "gps_t_s" in log) else []
    for k in range(k0, k1 or len(t_us)):
        while j < len(gt) and gt[j] <= t_us[k]:
            est.update_gps_velocity(int(gt[j]), log["gps_vel_n_m_s"][j])
            j += 1
        out = est.update(int(t_us[k]), log["gyro_b_rad_s"][k], log["accel_b_m_s2"][k], log["mag_b"][k])
    return out


def _err_deg(est, log, k):
    q = np.asarray(est.quat)
    return math.degrees(2 * math.asin(min(1.0, float(np.linalg.norm(
        np.cross(q[:3], log["quat_true"][k][:3]) + q[3] * log["quat_true"][k][:3] - log["quat_true"][k][3] * q[:3])))))


@pytest.fixture(scope="module")
def long_log():
    from autopilot.study.data import generate
    return generate(seed=4, duration_s=30.0, rate_hz=100.0, variant="report", mag_ref_ned=MAG_I,
                    declination_rad=DECL)


@pytest.mark.parametrize("typ", list(EST_TYPE))
def test_every_estimator_converges_from_a_wrong_start(typ, long_log):
    study_log = long_log
    est = make_estimator(typ, rate_hz=100.0, mag_ref_ned=MAG_I, declination_rad=DECL)
    # far from the truth; QUEST-pseudo's rotation about the field converges with a ~10 s time constant
    # (errata note), so it gets a smaller error to recover from in 30 s
    wrong = [40.0, -30.0, 120.0] if typ != EST_TYPE.QUEST_PSEUDO else [15.0, -10.0, -150.0]
    est.reset(euler_to_quat(np.radians(wrong)))
    n = len(study_log["t_s"])
    _feed(est, study_log, 0, n - 300)
    errs = []
    for k in range(n - 300, n):                                          # the last 3 s
        e = _feed(est, study_log, k, k + 1)
        errs.append(_err_deg(e, study_log, k))
    assert isinstance(e, AttitudeEstimate) and e.valid
    limit = 12.0 if typ <= EST_TYPE.QUEST else 5.0                        # raw solvers are noisy
    assert math.sqrt(np.mean(np.square(errs))) < limit
    assert all(math.isfinite(v) for v in e.quat + e.euler_rad + e.rates_b_rad_s + e.gyro_bias_b_rad_s)
    assert e.t_us == int(round(study_log["t_s"][-1] * 1e6))


@pytest.mark.parametrize("typ", list(EST_TYPE))
def test_bad_samples_are_skipped_never_nan(typ, study_log):
    est = make_estimator(typ, rate_hz=100.0, mag_ref_ned=MAG_I, declination_rad=DECL)
    first = est.update(0, (0, 0, 0), (0, 0, float("nan")), (1, 0, 0))
    assert not first.valid and all(math.isfinite(v) for v in first.quat)
    good = _feed(est, study_log, 0, 300)
    t = good.t_us
    bad_inputs = [
        (t + 10_000, (np.nan, 0, 0), (0, 0, -9.8), (1, 0, 0)),
        (t + 10_000, (0, 0, 0), (0, 0, 0), (1, 0, 0)),
        (t + 10_000, (0, 0, 0), (0, 0, -9.8), (0, 0, 0)),
        (t + 10_000, (0, 0, 0), (np.inf, 0, -9.8), (1, 0, 0)),
        (t + 10_000, (0, 0, 0), (0, 0, -9.8), (1, 0)),
        (t, (0, 0, 0), (0, 0, -9.8), (1, 0, 0)),                        # same time
        (t - 5_000, (0, 0, 0), (0, 0, -9.8), (1, 0, 0)),                # time going back
        ("x", (0, 0, 0), (0, 0, -9.8), (1, 0, 0)),
    ]
    for args in bad_inputs:
        e = est.update(*args)
        assert not e.valid
        assert e.quat == good.quat and e.gyro_bias_b_rad_s == good.gyro_bias_b_rad_s
    e = _feed(est, study_log, 300, 400)                                  # carries on
    assert e.valid and _err_deg(e, study_log, 399) < 20.0
    est.update_gps_velocity(e.t_us, (np.nan, 0, 0))                     # ignored, no exception


def test_estimate_is_frozen_and_enum_values():
    e = AttitudeEstimate(1, (0, 0, 0, 1), (0, 0, 0), (0, 0, 0), (0, 0, 0), True)
    with pytest.raises(AttributeError):          # immutable (a NamedTuple; a frozen dataclass raised its subclass)
        e.valid = False
    assert e._replace(valid=False).valid is False and e.valid is True
    assert [int(t) for t in EST_TYPE] == list(range(7))
    with pytest.raises(TypeError):
        make_estimator(EST_TYPE.MEKF, rate_hz=120.0, mag_ref_ned=MAG_I, declination_rad=DECL, no_such_gain=1)
    with pytest.raises(ValueError):
        make_estimator(9, rate_hz=120.0, mag_ref_ned=MAG_I, declination_rad=DECL)


def test_reset_is_jolt_free(study_log):
    a = make_estimator(EST_TYPE.GYRO_TILT_COMPASS, rate_hz=100.0, mag_ref_ned=MAG_I, declination_rad=DECL)
    e = _feed(a, study_log, 0, 600)
    for typ in (EST_TYPE.MEKF, EST_TYPE.QUEST_PSEUDO, EST_TYPE.GYRO_TILT_COMPASS):
        b = make_estimator(typ, rate_hz=100.0, mag_ref_ned=MAG_I, declination_rad=DECL)
        b.reset(e.quat, e.gyro_bias_b_rad_s)
        k = 600
        e2 = b.update(int(study_log["t_s"][k] * 1e6), study_log["gyro_b_rad_s"][k], study_log["accel_b_m_s2"][k],
                      study_log["mag_b"][k])
        assert same_attitude(e2.quat, e.quat, math.radians(1.0))


def test_gyro_tilt_compass_alpha_keeps_time_constant():
    a100 = make_estimator(EST_TYPE.GYRO_TILT_COMPASS, rate_hz=100.0, mag_ref_ned=MAG_I, alpha=0.02)
    a120 = make_estimator(EST_TYPE.GYRO_TILT_COMPASS, rate_hz=120.0, mag_ref_ned=MAG_I)
    assert a100.params.tau_s == pytest.approx(a120.params.tau_s)
    assert 1 - math.exp(-(1 / 120) / a120.params.tau_s) == pytest.approx(0.0167, abs=1e-4)


def test_mekf_estimates_bias_and_holds_under_thrust_only():
    from autopilot.study.data import generate
    log = generate(seed=5, duration_s=30.0, rate_hz=100.0, variant="thrust", mag_ref_ned=MAG_I, declination_rad=DECL)
    est = make_estimator(EST_TYPE.MEKF, rate_hz=100.0, mag_ref_ned=MAG_I, declination_rad=DECL)
    errs = []
    t_us = np.round(log["t_s"] * 1e6).astype(int)
    gt = np.round(log["gps_t_s"] * 1e6).astype(int)
    j = 0
    for k in range(len(t_us)):
        while j < len(gt) and gt[j] <= t_us[k]:
            est.update_gps_velocity(int(gt[j]), log["gps_vel_n_m_s"][j])
            j += 1
        e = est.update(int(t_us[k]), log["gyro_b_rad_s"][k], log["accel_b_m_s2"][k], log["mag_b"][k])
        if log["t_s"][k] >= 5.0:
            l_e = quat_to_dcm(np.array(e.quat))[:, 2]
            l_t = quat_to_dcm(log["quat_true"][k])[:, 2]
            errs.append(math.degrees(math.acos(min(1.0, float(l_e @ l_t)))))
    assert math.sqrt(np.mean(np.square(errs))) < 2.5
    assert np.allclose(e.gyro_bias_b_rad_s, math.radians(0.25), atol=math.radians(0.15))


def test_mekf_step_is_pure():
    est = make_estimator(EST_TYPE.MEKF, rate_hz=100.0, mag_ref_ned=MAG_I, declination_rad=DECL)
    est.update(0, (0.0, 0.0, 0.0), (0.0, 0.0, -9.8), tuple(MAG_I))
    s0 = est.state
    s1 = mekf_step(est.params, s0, 0.01, (0.1, 0.0, 0.0), (0.0, 0.0, -9.8), tuple(MAG_I))
    assert s1 is not s0 and est.state is s0 and s0.P.flags.writeable is False


# -- the MEKF in manoeuvres with late GPS velocity (closed-loop bug: 20-120 deg jumps from the re-alignment) --

G0 = 9.80665


def _bang_bang_log(seed, duration_s=40.0, rate_hz=120.0, gps_delay_s=0.2, amp=1.0):
    """Thrust-only flight repositioning bang-bang: roll +-22 deg, pitch +-18 deg (smoothed square waves,
    transitions at ~150 deg/s), 6-8 m/s velocity swings; report sensors; GPS velocity at 5 Hz, 0.1 m/s noise,
    cm/s quantised (HIL_GPS), the velocity of ``gps_delay_s`` before its time stamp (the plant's latency)."""
    from autopilot.study.data import euler_rates_to_body
    from autopilot.estimation.rotations import euler_to_dcm
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * rate_hz))
    t = np.arange(n) / rate_hz
    w, d = 2.0 * math.pi, math.radians

    def square(a, f, p, k=3.0):
        th = np.tanh(k * np.sin(w * f * t + p))
        return (amp * d(a) * th / math.tanh(k),
                amp * d(a) * k * w * f * np.cos(w * f * t + p) * (1.0 - th ** 2) / math.tanh(k))

    ph, dph = square(22.0, 0.25, 0.0)
    th, dth = square(18.0, 0.2, 1.0)
    ps = d(-142.0) + amp * d(40.0) * np.sin(w * 0.05 * t)
    dps = amp * d(40.0) * w * 0.05 * np.cos(w * 0.05 * t)
    euler = np.stack([ph, th, ps], -1)
    T = euler_to_dcm(euler)
    f = np.zeros((n, 3))
    f[:, 2] = -G0 / (np.cos(ph) * np.cos(th))                              # rotor thrust only, height held
    a_n = np.array([0.0, 0.0, G0]) + np.einsum("nji,nj->ni", T, f)
    v = np.zeros((n, 3))
    v[1:] = np.cumsum(0.5 * (a_n[1:] + a_n[:-1]) / rate_hz, axis=0)
    lag = int(round(gps_delay_s * rate_hz))
    idx = np.arange(lag, n, int(round(rate_hz / 5.0)))
    m_i = MAG_I / 1e5
    return {"t_s": t, "quat_true": euler_to_quat(euler), "gps_t_s": t[idx],
            "gps_vel_n_m_s": np.round((v[idx - lag] + rng.normal(0.0, 0.1, (len(idx), 3))) * 100.0) / 100.0,
            "accel_b_m_s2": f + rng.normal(0.0, 0.3 * G0, (n, 3)),
            "gyro_b_rad_s": (euler_rates_to_body(euler, np.stack([dph, dth, dps], -1)) + d(0.25)
                             + rng.normal(0.0, d(0.25), (n, 3))),
            "mag_b": np.einsum("nij,j->ni", T, m_i) + rng.normal(0.0, 0.02 * np.linalg.norm(m_i), (n, 3))}


def _run_errors(est, log):
    """-> (attitude error deg, tilt error deg) per sample."""
    t_us = np.round(log["t_s"] * 1e6).astype(int)
    gt = np.round(log["gps_t_s"] * 1e6).astype(int) if "gps_t_s" in log else []
    j, ang, tilt = 0, [], []
    for k in range(len(t_us)):
        while j < len(gt) and gt[j] <= t_us[k]:
            est.update_gps_velocity(int(gt[j]), log["gps_vel_n_m_s"][j])
            j += 1
        e = est.update(int(t_us[k]), log["gyro_b_rad_s"][k], log["accel_b_m_s2"][k], log["mag_b"][k])
        ang.append(_err_deg(e, log, k))
        l_e, l_t = quat_to_dcm(np.array(e.quat))[:, 2], quat_to_dcm(log["quat_true"][k])[:, 2]
        tilt.append(math.degrees(math.acos(min(1.0, float(l_e @ l_t)))))
    return np.array(ang), np.array(tilt)


@pytest.mark.parametrize("seed", [7, 9])
def test_mekf_manoeuvres_with_late_gps_do_not_jump(seed):
    """The old filter (GPS acceleration held and 0.2 s late, re-alignment on 1 s of large innovations)
    jumped by 64-107 deg on this log; now: no re-alignment, error bounded, no step in it."""
    log = _bang_bang_log(seed)
    est = make_estimator(EST_TYPE.MEKF, rate_hz=120.0, mag_ref_ned=MAG_I, declination_rad=DECL)
    est.reset(tuple(log["quat_true"][0]), (0.0, 0.0, 0.0))
    ang, tilt = _run_errors(est, log)
    m = log["t_s"] >= 5.0
    assert est.state.aligned and est.state.t0_us == 0                    # never re-aligned
    assert ang[m].max() < 5.0 and math.sqrt(np.mean(np.square(ang[m]))) < 2.0
    assert math.sqrt(np.mean(np.square(tilt[m]))) < 1.2 and tilt[m].max() < 3.0
    assert np.abs(np.diff(ang)).max() < 2.0                              # no jump anywhere (was 20-100 deg)
    # the latency matters: the same filter told the GPS is on time does worse
    late = make_estimator(EST_TYPE.MEKF, rate_hz=120.0, mag_ref_ned=MAG_I, declination_rad=DECL, gps_delay_s=0.0)
    late.reset(tuple(log["quat_true"][0]), (0.0, 0.0, 0.0))
    ang0, tilt0 = _run_errors(late, log)
    assert np.mean(np.square(tilt0[m])) > np.mean(np.square(tilt[m]))


def test_mekf_thrust_only_with_late_gps_within_issue_bound():
    from autopilot.study.data import generate
    log = generate(seed=5, duration_s=30.0, rate_hz=100.0, variant="thrust", mag_ref_ned=MAG_I, declination_rad=DECL)
    log = dict(log, gps_t_s=log["gps_t_s"] + 0.2)                      # each fix arrives 0.2 s late
    est = make_estimator(EST_TYPE.MEKF, rate_hz=100.0, mag_ref_ned=MAG_I, declination_rad=DECL)
    _, tilt = _run_errors(est, log)
    m = log["t_s"] >= 5.0
    assert math.sqrt(np.mean(np.square(tilt[m]))) < 2.5
    assert est.state.aligned and est.state.t0_us == 500_000             # the start-up alignment only


def test_mekf_realigns_after_a_bad_reset_in_hover_with_gps():
    """The innovation monitor still recovers a wrong reset when the vehicle is quiet (hover, GPS on)."""
    log = _bang_bang_log(3, duration_s=12.0, amp=0.0)
    est = make_estimator(EST_TYPE.MEKF, rate_hz=120.0, mag_ref_ned=MAG_I, declination_rad=DECL)
    est.reset(euler_to_quat(np.radians([40.0, -30.0, 120.0])))
    ang, _ = _run_errors(est, log)
    assert est.state.t0_us > 0                                           # re-aligned
    assert ang[-120:].max() < 3.0


def test_mekf_switched_in_during_a_manoeuvre_does_not_jump():
    """An EST_TYPE switch in flight: a new MEKF reset from the current attitude, GPS only from then on."""
    log = _bang_bang_log(11, duration_s=20.0)
    k0 = int(10.3 * 120)                                                 # mid-transition, ~25 deg tilt
    sub = {k: (v[k0:] if k != "gps_t_s" and k != "gps_vel_n_m_s" else v) for k, v in log.items()}
    keep = log["gps_t_s"] >= log["t_s"][k0]
    sub["gps_t_s"], sub["gps_vel_n_m_s"] = log["gps_t_s"][keep], log["gps_vel_n_m_s"][keep]
    est = make_estimator(EST_TYPE.MEKF, rate_hz=120.0, mag_ref_ned=MAG_I, declination_rad=DECL)
    est.reset(tuple(sub["quat_true"][0]), (math.radians(0.25),) * 3)
    ang, tilt = _run_errors(est, sub)
    assert ang.max() < 3.0 and tilt.max() < 2.0                          # was 3.4 deg: gravity pulled at once
    assert est.state.t0_us == int(round(log["t_s"][k0] * 1e6))           # never re-aligned


def test_mekf_gps_outage_in_manoeuvres_degrades_smoothly():
    """7 s without GPS in the bang-bang flight: gravity is then the accelerometer's reference (wrong by the
    manoeuvre), the soft gate bounds its pull, the monitor stays off; GPS back: it recovers, never jumps."""
    log = _bang_bang_log(9)
    keep = (log["gps_t_s"] < 15.0) | (log["gps_t_s"] > 22.0)
    log = dict(log, gps_t_s=log["gps_t_s"][keep], gps_vel_n_m_s=log["gps_vel_n_m_s"][keep])
    est = make_estimator(EST_TYPE.MEKF, rate_hz=120.0, mag_ref_ned=MAG_I, declination_rad=DECL)
    est.reset(tuple(log["quat_true"][0]))
    ang, tilt = _run_errors(est, log)
    t = log["t_s"]
    assert tilt[(t >= 15.0) & (t < 22.0)].max() < 6.0
    assert tilt[t >= 30.0].max() < 2.5                                  # recovered
    assert est.state.t0_us == 0 and np.abs(np.diff(ang[t >= 5.0])).max() < 1.0


def test_mekf_learns_an_uncalibrated_hard_iron_in_manoeuvres():
    """The `typical` plant's hard iron (0.09, -0.07, 0.08) G, 29 % of the field, uncalibrated: as a
    direction only, the field pulls the MEKF 15-18 deg off (tilt included); with the body-field states
    (``mag_ref_scale``: the field vector against the WMM) the offset is learned to 5 mG and the error
    falls to the filter's few degrees within 10 s of manoeuvring."""
    hard_iron = np.array([0.09, -0.07, 0.08])
    log = _bang_bang_log(7, duration_s=30.0)
    log["mag_b"] = log["mag_b"] + hard_iron
    t = log["t_s"]
    late = t >= 10.0
    errs = {}
    for scale in (0.0, 1e-5):
        est = make_estimator(EST_TYPE.MEKF, rate_hz=120.0, mag_ref_ned=MAG_I, declination_rad=DECL,
                             mag_ref_scale=scale)
        ang, tilt = _run_errors(est, log)
        errs[scale] = (ang, tilt, est)
    ang, tilt, est = errs[1e-5]
    assert ang[late].max() < 4.0 and tilt[late].max() < 2.5
    assert np.abs(np.array(est.state.ofs) * np.linalg.norm(MAG_I) * 1e-5 - hard_iron).max() < 0.005
    assert est.state.t0_us == 500_000 and est.state.P.shape == (9, 9)    # no re-alignment
    ang0, tilt0, est0 = errs[0.0]
    assert ang0[late].min() > 10.0 and tilt0[late].max() > 8.0 and est0.state.P.shape == (6, 6)


def test_mekf_body_field_standing_still():
    """Standing still the heading and the horizontal offset are nearly one unknown: the heading error
    (TRIAD of the raw field at the start, 35 deg here) does not grow with the 0.25 deg/s gyro bias, the
    hard iron does not hold the tilt off (as a direction it does, by 15 deg), and the vertical offset is
    found."""
    hard_iron = np.array([0.09, -0.07, 0.08])
    log = _bang_bang_log(3, duration_s=15.0, amp=0.0)
    log["mag_b"] = log["mag_b"] + hard_iron
    t = log["t_s"]
    est = make_estimator(EST_TYPE.MEKF, rate_hz=120.0, mag_ref_ned=MAG_I, declination_rad=DECL, mag_ref_scale=1e-5)
    ang, tilt = _run_errors(est, log)
    assert tilt[t >= 10.0].max() < 4.5
    assert abs(est.state.ofs[2] * np.linalg.norm(MAG_I) * 1e-5 - hard_iron[2]) < 0.01
    assert ang[-1] <= ang[t >= 5.0][0] + 1.0                             # not wandering off with the gyro bias
    unit = make_estimator(EST_TYPE.MEKF, rate_hz=120.0, mag_ref_ned=MAG_I, declination_rad=DECL)
    _, tilt0 = _run_errors(unit, log)
    assert tilt0[t >= 10.0].min() > 10.0
