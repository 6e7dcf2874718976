"""The horizontal inertial navigation filter (autopilot.estimation.inertial_nav): fast, synthetic inputs."""
import math

import numpy as np
import pytest

from autopilot.estimation.inertial_nav import GRAVITY_M_S2, InertialNav, InsGains
from autopilot.estimation.rotations import euler_to_dcm, euler_to_quat

RATE = 120
DT_US = 1_000_000 // RATE             # 8333 us (the test clock: 119.9 Hz)
LEVEL_Q = (0.0, 0.0, 0.0, 1.0)
HOVER_F = (0.0, 0.0, -GRAVITY_M_S2)     # specific force at rest, level


def _fly(ins, seconds, accel_ned=(0.0, 0.0), p0=(0.0, 0.0), v0=(0.0, 0.0), latency_s=0.2, t0_us=0,
         euler=(0.0, 0.0, 0.0), gps_noise=0.0, vel_noise=0.0, accel_noise=0.0, rng=None, gps_every=24,
         gps_pos_bias=(0.0, 0.0), fix=True):
    """Truth with constant NED acceleration; IMU at 120 Hz, GPS at 5 Hz delayed by ``latency_s``.

    Returns the truth (t_us, p, v) history as arrays and the time of the last sample.
    """
    rng = rng or np.random.default_rng(0)
    T_IB = euler_to_dcm(euler)
    q = tuple(euler_to_quat(euler))
    a = np.array([accel_ned[0], accel_ned[1], 0.0])
    f_b = T_IB @ (a - np.array([0.0, 0.0, GRAVITY_M_S2]))     # f_B = T_IB (dv/dt - g)
    n = int(round(seconds * RATE))
    delay = int(round(latency_s * RATE))
    ts, ps, vs = [], [], []
    for k in range(n + 1):
        t = t0_us + k * DT_US
        tt = k * DT_US * 1e-6
        p = np.array(p0) + np.array(v0) * tt + 0.5 * a[:2] * tt * tt
        v = np.array(v0) + a[:2] * tt
        ts.append(t), ps.append(p), vs.append(v)
        if fix and k % gps_every == 0 and k >= delay:
            j = k - delay
            ins.correct(t, ps[j] + np.array(gps_pos_bias) + gps_noise * rng.standard_normal(2),
                        vs[j] + vel_noise * rng.standard_normal(2))
        ins.propagate(t, f_b + accel_noise * rng.standard_normal(3), q)
    return np.array(ts), np.array(ps), np.array(vs)


def test_static_converges_to_the_gps():
    ins = InertialNav(InsGains(tc_pos_s=2.0, tc_vel_s=0.6))
    # the first fix resets; an accelerometer that reads 0.2 m/s^2 north of the truth (a 1.2 deg tilt
    # error) is trimmed out by the acceleration correction, and a 1 m offset in the GPS is followed
    rng = np.random.default_rng(1)
    T_IB = euler_to_dcm((0.0, 0.0, 0.3))
    f_b = T_IB @ np.array([0.2, 0.0, -GRAVITY_M_S2])
    q = tuple(euler_to_quat((0.0, 0.0, 0.3)))
    for k in range(RATE * 30):
        t = k * DT_US
        if k % 24 == 0:
            ins.correct(t, (5.0 + 0.02 * rng.standard_normal(), -3.0), (0.0, 0.0))
        ins.propagate(t, f_b, q)
    assert ins.resets == 1
    assert ins.pos_ne == pytest.approx((5.0, -3.0), abs=0.03)
    assert ins.vel_ne == pytest.approx((0.0, 0.0), abs=0.01)
    assert ins.accel_corr_ne == pytest.approx((-0.2, 0.0), abs=0.01)
    assert ins.valid_at(ins.t_us)


def test_constant_acceleration_is_tracked_without_the_gps_lag():
    ins = InertialNav(InsGains(latency_s=0.2))
    ts, ps, vs = _fly(ins, 6.0, accel_ned=(1.0, -0.5), v0=(2.0, 1.0), euler=(0.05, -0.1, 2.0))
    # the state is now, not 0.2 s ago: the raw GPS would lag by v*0.2 (~0.5 m) and a*0.2 (0.2 m/s)
    assert ins.pos_ne == pytest.approx(tuple(ps[-1]), abs=0.02)
    assert ins.vel_ne == pytest.approx(tuple(vs[-1]), abs=0.01)
    assert ins.accel_corr_ne == pytest.approx((0.0, 0.0), abs=0.01)


def test_delayed_fix_is_compared_with_the_delayed_state():
    # the same flight with the latency known and unknown to the filter: knowing it, no error
    good = InertialNav(InsGains(latency_s=0.2))
    bad = InertialNav(InsGains(latency_s=0.0))
    kw = dict(accel_ned=(0.0, 0.0), v0=(3.0, -2.0), latency_s=0.2)
    _, ps, vs = _fly(good, 10.0, **kw)
    _fly(bad, 10.0, **kw)
    err_good = math.dist(good.pos_ne, ps[-1])
    err_bad = math.dist(bad.pos_ne, ps[-1])
    assert err_good < 0.01
    assert err_bad > 0.4                      # ~ v * 0.2 s = 0.72 m behind
    assert math.dist(good.vel_ne, vs[-1]) < 0.01


def test_first_fix_is_extrapolated_over_the_latency():
    ins = InertialNav(InsGains(latency_s=0.2))
    assert ins.pos_ne is None and not ins.valid_at(0)
    ins.propagate(1_000_000, HOVER_F, LEVEL_Q)
    ins.correct(1_000_000, (10.0, 0.0), (2.0, 0.0))
    assert ins.pos_ne == pytest.approx((10.4, 0.0))
    assert ins.vel_ne == (2.0, 0.0)


def test_noisy_sensors_give_a_smooth_velocity():
    ins = InertialNav(InsGains())
    rng = np.random.default_rng(3)
    errs = []
    for seg in range(8):
        t0 = seg * RATE * DT_US
        # propagate one second at a time so that the truth restarts from the filter's reference
        ts, ps, vs = _fly(ins, 1.0, v0=(1.0, 0.0), p0=(seg * 1.0, 0.0), t0_us=t0, accel_noise=0.3 * GRAVITY_M_S2,
                          vel_noise=0.1, gps_noise=0.05, rng=rng)
        if seg >= 3:
            errs.append(math.dist(ins.vel_ne, vs[-1]))
    assert max(errs) < 0.35
    assert ins.resets == 1 and ins.glitches == 0


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_bad_samples_are_skipped_never_nan(bad):
    ins = InertialNav(InsGains())
    _fly(ins, 2.0, v0=(1.0, 0.0))
    t = ins.t_us
    before = ins.skipped
    assert not ins.propagate(t + DT_US, (bad, 0.0, -GRAVITY_M_S2), LEVEL_Q)
    assert not ins.propagate(t + 2 * DT_US, HOVER_F, (bad, 0.0, 0.0, 1.0))
    assert not ins.propagate(t + 3 * DT_US, HOVER_F, (0.0, 0.0, 0.0, 0.0))
    assert not ins.propagate(t + 4 * DT_US, (1e6, 0.0, 0.0), LEVEL_Q)      # beyond any accelerometer's range
    assert not ins.propagate(t + 3 * DT_US, HOVER_F, LEVEL_Q)              # time going back
    assert not ins.propagate(t + 5 * DT_US, HOVER_F, None)                 # no attitude
    assert ins.skipped == before + 6
    assert not ins.correct(t + 5 * DT_US, (bad, 0.0), (1.0, 0.0))
    assert ins.correct(t + 6 * DT_US, (2.2, 0.0), (1.0, bad))            # the velocity alone is dropped
    assert all(math.isfinite(x) for x in (*ins.pos_ne, *ins.vel_ne, *ins.accel_corr_ne))
    # the skipped samples propagated with the last good acceleration: still flying at 1 m/s north
    assert ins.vel_ne == pytest.approx((1.0, 0.0), abs=0.02)


def test_glitch_and_timeout_reset_and_old_fix_dropped():
    ins = InertialNav(InsGains(glitch_m=10.0))
    _fly(ins, 2.0)
    t = ins.t_us
    assert not ins.correct(t - 100_000, (0.0, 0.0))                       # older than the last fix
    assert ins.correct(t + DT_US, (50.0, 0.0), (0.0, 0.0))               # a 50 m jump: reset to it
    assert ins.glitches == 1 and ins.resets == 2
    assert ins.pos_ne[0] == pytest.approx(50.0)
    # no fix for 2 s: invalid; the next fix starts again
    for k in range(2, 2 + 2 * RATE):
        ins.propagate(t + k * DT_US, HOVER_F, LEVEL_Q)
    assert not ins.valid_at(ins.t_us)
    ins.correct(ins.t_us, (1.0, 2.0), (0.0, 0.0))
    assert ins.resets == 3 and ins.valid_at(ins.t_us)


def test_gains_from_params():
    g = InsGains.from_params({"INS_TC_POS": 3.0, "INS_TC_VEL": 0.0, "INS_GPS_DELAY": 0.1, "INS_GLITCH_M": 5.0})
    assert (g.tc_pos_s, g.tc_vel_s, g.latency_s, g.glitch_m) == (3.0, 0.0, 0.1, 5.0)
    from autopilot import params as P
    d = InsGains.from_params(P.defaults())
    assert d.tc_pos_s == P.BY_NAME["INS_TC_POS"].default
    # position only (INS_TC_VEL = 0, the AP_InertialNav filter): still tracks a constant velocity
    ins = InertialNav(g)
    _, ps, vs = _fly(ins, 20.0, v0=(1.0, 1.0), latency_s=0.1)
    assert math.dist(ins.pos_ne, ps[-1]) < 0.02 and math.dist(ins.vel_ne, vs[-1]) < 0.01


class _EagerRing(InertialNav):
    """The ring as it was kept before corrections were applied on read: every correction made to every
    entry at once, when the fix arrives."""

    def correct(self, t_us, pos_ne, vel_ne=None):
        used = super().correct(t_us, pos_ne, vel_ne)
        self.hist = type(self.hist)(self._corrected(j) for j in range(len(self.hist)))
        self._pending.clear()
        return used


@pytest.mark.parametrize("latency_s, gps_every", [(0.2, 24), (0.05, 7), (0.4, 11)])
def test_corrections_applied_on_read_equal_every_entry_corrected_at_once(latency_s, gps_every):
    # noisy sensors, fixes at an uneven rate and a glitch: the same state, bit for bit, at every sample
    lazy, eager = (cls(InsGains(tc_pos_s=2.0, tc_vel_s=0.6, latency_s=latency_s, glitch_m=8.0))
                   for cls in (InertialNav, _EagerRing))
    runs = [(ins, np.random.default_rng(3)) for ins in (lazy, eager)]
    for k in range(RATE * 20):
        t = k * DT_US
        for ins, rng in runs:
            if k % gps_every == 0 or k % 97 == 0:
                jump = 20.0 if k >= RATE * 9 else 0.0     # the receiver jumps 20 m
                ins.correct(t, (1.0 + jump + rng.standard_normal(), rng.standard_normal()),
                            (0.1 * rng.standard_normal(), 0.0))
            ins.propagate(t, tuple(HOVER_F + 0.3 * rng.standard_normal(3)), LEVEL_Q)
        assert (lazy.p, lazy.v, lazy.b, lazy.residual) == (eager.p, eager.v, eager.b, eager.residual)
    assert lazy.glitches == eager.glitches >= 1 and lazy.resets == eager.resets == 1 + lazy.glitches
    assert len(lazy._pending) <= len(lazy.hist) // gps_every + 2     # kept only while an entry needs it
