"""Estimator 7 (beyond the report): a multiplicative extended Kalman filter (MEKF) with gyro bias
and accelerometer compensation for the vehicle's acceleration from (delayed) GPS velocity.

State: the attitude quaternion q (scalar-last, T_IB = A(q)), the gyro bias b; error
state x = [dtheta; db] (6), with the true attitude q = dq(dtheta) (x) q^ (Shuster's
product, A(q) = A(dq) A(q^)) and covariance P (6x6).  Lefferts, Markley & Shuster,
"Kalman filtering for spacecraft attitude estimation", JGCD 5(5), 1982; Markley &
Crassidis, "Fundamentals of Spacecraft Attitude Determination and Control", ch. 6.

With body-field states (below) also the body-frame field offset d, error state [dtheta; db; dd] (9).

Propagation, every IMU sample (pure float math):
    w^ = w_m - b^,   q^(k+1) = [cos(|w^|dt/2) I + sin(|w^|dt/2)/|w^| Omega(w^)] q^(k)   (eq. 35, E5)
    dtheta' = -[w^ x] dtheta - db - n_g,   db' = n_b
Measurements, unit vectors b (body) against references r (NED), b^ = A(q^) r,
H = [[b^ x], 0], y = b - b^:

* magnetometer, every ``meas_period_s`` (25 ms): b = mean m / |.|, r = m^I/|m^I| (the full
  NED field, E12);
* or, with body-field states (``mag_ref_scale`` > 0: the magnetometer's unit per unit of
  ``mag_ref_ned``, 1e-5 for gauss against the WMM's nT), the field VECTOR in units of |B| = |m^I|:
      b = mean m / |B| = A(q) r + d + noise,   b^ = A(q^) r + d^,   H = [[A(q^) r x], 0, I],
  the error state grows to [dtheta; db; dd] (9) and d (a body-fixed offset: the uncalibrated hard
  iron, the motor current's field, the mean soft-iron error) is a random walk (``mag_offset_rw``,
  from ``mag_offset_sigma``).  Standing still, heading and horizontal d are nearly one unknown; a
  turn (the field rotates in the body, d does not) or an acceleration (the GPS-compensated
  accelerometer below sees the heading) separates them, so an uncalibrated compass is calibrated
  in flight (ArduPilot EKF3's body-field states, COMPASS_LEARN);
* accelerometer WITH GPS velocity, once per GPS fix.  The specific force is
  f = T_IB (a_n - g_n) (E13): in a manoeuvre a helicopter feels rotor thrust, not gravity.
  Over the interval between two fixes, integrated, that is exactly
      int T_BI f dt = dv_n - g_n dt_gps      (dv_n = v_k - v_(k-1)),
  so the filter integrates f in a gyro-only ("dead-reckoned") frame, C(t) = sum A(q_g)^T f dt,
  keeps C(t) for the last second, and when fix k arrives fuses
      b = -A(q_g now) [C(t_k - L) - C(t_(k-1) - L)] / |.|   against   r = (g_n dt - dv_n)/|.|,
  L = ``gps_delay_s`` (0.2 s): the GPS velocity is the vehicle's velocity L before its time
  stamp, so it is compared with the accelerometer of the SAME interval (a delayed
  measurement; the gyro-only rotation from then to now, A(q_g now) A(q_g then)^T, carries
  the old body frame into the current one, so the update corrects the current state).
  Noise per axis of the direction: (s_a^2 dt_s T + 2 s_v^2 + (s_c T)^2) / |g T - dv|^2,
  with s_a the accelerometer noise per sample, s_v ``gps_vel_noise_m_s``, s_c
  ``accel_comp_noise_m_s2`` (model error), T = t_k - t_(k-1).
* accelerometer WITHOUT GPS (none yet, or none for ``gps_timeout_s``): every 25 ms,
  b = -mean f/|.| against gravity, noise inflated by ``accel_nogps_factor``.

A soft gate protects the accelerometer update: when the normalised innovation y^T S^-1 y
exceeds ``acc_gate_sigma``^2 the measurement noise is scaled by the excess (a vector that does
not fit, e.g. a missed acceleration, can pull the attitude by a bounded amount, not yank it).

Multi-rate, to be cheap at 120 Hz in Python: the attitude is propagated every sample; the
vectors are accumulated in the current body frame (each sample rotated forward with the gyro)
and the covariance is propagated every ``meas_period_s`` in one step,
    Phi = [[A(q^_now) A(q^_then)^T, -dt_int (I + A A^T)/2], [0, I]],
    Q = diag(s_g^2 dt_int I, s_b^2 dt_int I[, s_d^2 dt_int I]).

Alignment: after a start from measurements the filter averages ``align_s`` (0.5 s) of
samples and starts from TRIAD of the averages (one raw sample can be tens of degrees off
with 0.3 g noise).  An innovation monitor re-aligns the same way (a wrong start, a bad
``reset``) only when ALL of these hold for ``realign_n`` (3) consecutive windows of
``realign_s`` (1 s): the mean innovation VECTOR, mapped to NED (a constant attitude error
gives a constant vector there, noise averages out), exceeds ``gate_acc_rad`` (10 deg) for the
accelerometer or ``gate_mag_rad`` (5 deg) for the magnetometer, beyond three times its noise;
the vehicle is NOT manoeuvring: every body rate below ``quiet_rate_rad_s`` and, with GPS,
every GPS acceleration (0.4 s differences) below ``quiet_acc_m_s2``.  The accelerometer gate
is off once GPS has been seen and then lost, and so is the whole monitor while GPS is lost.  A
manoeuvre resets the count: in flight the filter does not jump.  After a ``reset`` without GPS yet,
the accelerometer waits ``gps_timeout_s`` for GPS before it is fused against gravity (an EST_TYPE
switch in a manoeuvre must not pull the attitude towards the thrust axis).

Noises (keyword gains), defaults = the report's study sensors (Sec. III, IV.C) and the
plant's "report" GPS:
``gyro_noise_rad_s`` 0.25 deg/s per sample at ``rate_hz`` (density s_g = that / sqrt(rate_hz)),
``gyro_bias_rw_rad_s2`` 1e-4 rad/s/sqrt(s), ``accel_noise_m_s2`` 0.30 g per axis, ``mag_noise`` 0.02
(fraction of the field), ``gps_vel_noise_m_s`` 0.1 m/s, ``gps_delay_s`` 0.2 s,
``accel_comp_noise_m_s2`` 0.5 m/s^2.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._small3 import _nis3, _rot, _rot_t, _skew_rows, _unit
from .rotations import dcm_t, euler_t, propagate_t, quat_mul_t
from .triad import triad_t

__all__ = ["MekfParams", "MekfState", "mekf_init", "mekf_step", "mekf_output", "mekf_gps", "mekf_blank"]

G0 = 9.80665
G_REF_I = (0.0, 0.0, 1.0)
_ZERO3 = (0.0, 0.0, 0.0)
_IDQ = (0.0, 0.0, 0.0, 1.0)


class MekfParams(NamedTuple):
    mag_ref_i: tuple[float, float, float]
    gyro_density: float          # rad/s/sqrt(Hz)
    bias_rw: float               # rad/s/sqrt(s)
    accel_sigma: float           # per-axis std of the unit gravity vector (accel noise / g)
    mag_sigma: float             # per-axis std of the unit field vector
    comp_sigma: float            # model error of the GPS-derived acceleration, m/s^2
    nogps_factor: float
    meas_period_s: float
    gps_timeout_s: float
    att0_sigma: float            # initial attitude std, rad
    bias0_sigma: float           # initial bias std, rad/s
    align_s: float               # start-up: average this long, then TRIAD of the averages
    realign_s: float             # innovation-monitor window
    gate_acc_rad: float
    gate_mag_rad: float
    gps_delay_s: float = 0.2     # GPS velocity latency, s
    gps_vel_sigma: float = 0.1   # GPS velocity noise per axis, m/s
    accel_noise: float = 0.30 * G0   # accelerometer noise per sample, m/s^2
    sample_dt: float = 0.01      # nominal IMU period, s
    acc_gate_sigma: float = 4.0  # soft gate on the accelerometer's normalised innovation
    realign_n: int = 3           # consecutive bad, quiet windows before a re-alignment
    quiet_rate: float = 1.0      # rad/s
    quiet_acc: float = 2.0       # m/s^2
    reset_sigma: float = math.radians(3.0)   # attitude std after ``reset`` (a given, presumably good, attitude)
    mag_field: float = 0.0       # |B| in the magnetometer's unit; > 0: body-field (hard-iron) states, else unit vectors
    ofs0_sigma: float = 0.25     # initial std of each body-field offset, fraction of |B|
    ofs_rw: float = 1e-3         # its random walk, fraction of |B| per sqrt(s) (motor current, soft iron)


class MekfState(NamedTuple):
    quat: tuple[float, float, float, float]
    bias: tuple[float, float, float]
    P: np.ndarray                # (6,6), read-only
    q_then: tuple[float, float, float, float]   # attitude at the last covariance update
    t_int: float                 # time since the last covariance update, s
    acc_sum: tuple[float, float, float]         # sum of f dt in the current body frame
    mag_sum: tuple[float, float, float]         # sum of m/|m| in the current body frame
    n: int
    rates: tuple[float, float, float]
    a_n: tuple[float, float, float]             # NED acceleration from the last two GPS fixes, m/s^2
    gps_t_us: int                               # time stamp of the last GPS fix (-1: none)
    gps_v: tuple[float, float, float]
    t_us: int                                   # time of the last IMU sample handled
    aligned: bool = True
    inn_t: float = 0.0                          # innovation-monitor window: time, count of bad windows
    inn_bad: int = 0
    inn_acc: tuple = (0.0, 0.0, 0.0, 0.0, 0)    # sum of NED residual vectors, sum of variances, count
    inn_mag: tuple = (0.0, 0.0, 0.0, 0.0, 0)
    quiet: bool = True                          # no manoeuvre seen in this window
    q_g: tuple = _IDQ                           # gyro-only attitude (dead-reckoned frame)
    c_hist: tuple = ()                          # ((t_us, Cx, Cy, Cz), ...) at update times, oldest first
    gps_pend: tuple | None = None               # (t1_us, v1, t2_us, v2): a GPS interval to fuse
    gps_prev2: tuple | None = None              # (t_us, v) of the fix before the last (quiet test)
    gps_seen: bool = False
    t0_us: int = -1                             # time of the (re)start
    from_reset: bool = False                    # started by ``reset`` (not re-aligned since)
    ofs: tuple = _ZERO3                         # body-field offset d (hard iron), fraction of |B| (mag_field > 0)


def _ro(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def _P0(p: MekfParams, att_sigma: float | None = None) -> np.ndarray:
    a = p.att0_sigma if att_sigma is None else att_sigma
    ofs = [p.ofs0_sigma ** 2] * 3 if p.mag_field > 0.0 else []
    return _ro(np.diag([a * a] * 3 + [p.bias0_sigma ** 2] * 3 + ofs))


_MON0 = (0.0, 0.0, 0.0, 0.0, 0)


def mekf_init(p: MekfParams, gyro, accel, mag, reset=None, t_us: int = -1) -> MekfState:
    if reset is not None:
        q, b = reset
    else:
        q = triad_t((-accel[0], -accel[1], -accel[2]), mag, G_REF_I, p.mag_ref_i)
        b = _ZERO3
    w = (gyro[0] - b[0], gyro[1] - b[1], gyro[2] - b[2])
    return MekfState(q, b, _P0(p, p.reset_sigma if reset is not None else None), q, 0.0, _ZERO3, _ZERO3, 0, w, _ZERO3, -1, _ZERO3, t_us,
                     reset is not None, q_g=q, t0_us=t_us, from_reset=reset is not None)


def mekf_blank(p: MekfParams) -> MekfState:
    """The state before any IMU sample: what :func:`mekf_gps` keeps GPS velocity in until the first one."""
    return MekfState(_IDQ, _ZERO3, _P0(p), _IDQ, 0.0, _ZERO3, _ZERO3, 0, _ZERO3, _ZERO3, -1, _ZERO3, -1)


def mekf_gps(p: MekfParams, s: MekfState, t_us: int, vel_n) -> MekfState:
    """Pure GPS-velocity step: record the interval since the previous fix for a delayed update."""
    v = tuple(vel_n)
    if s.gps_t_us >= 0 and t_us <= s.gps_t_us:
        return s                                                # non-monotonic fix: ignored
    if s.gps_t_us >= 0 and (t_us - s.gps_t_us) * 1e-6 <= p.gps_timeout_s:
        dt = (t_us - s.gps_t_us) * 1e-6
        a = tuple((v[i] - s.gps_v[i]) / dt for i in range(3))
        pend = (s.gps_t_us, s.gps_v, t_us, v)
        prev2 = (s.gps_t_us, s.gps_v)
        quiet = s.quiet
        if s.gps_prev2 is not None:                             # manoeuvre test over two intervals
            t0, v0 = s.gps_prev2
            d2 = (t_us - t0) * 1e-6
            if d2 > 0.0:
                ah = math.sqrt((v[0] - v0[0]) ** 2 + (v[1] - v0[1]) ** 2 + (v[2] - v0[2]) ** 2) / d2
                if ah > p.quiet_acc:
                    quiet = False
        return s._replace(a_n=a, gps_t_us=t_us, gps_v=v, gps_pend=pend, gps_prev2=prev2, quiet=quiet,
                          gps_seen=True)
    return s._replace(a_n=_ZERO3, gps_t_us=t_us, gps_v=v, gps_pend=None, gps_prev2=None, gps_seen=True)


def _c_at(hist, t_us):
    """C at t_us by linear interpolation in the history, or None when not covered."""
    if not hist or t_us < hist[0][0] or t_us > hist[-1][0]:
        return None
    for i in range(len(hist) - 1, 0, -1):
        t0 = hist[i - 1][0]
        if t0 <= t_us:
            a, b = hist[i - 1], hist[i]
            span = b[0] - t0
            f = (t_us - t0) / span if span > 0 else 1.0
            return (a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2]), a[3] + f * (b[3] - a[3]))
    return hist[0][1:]


_I3 = np.eye(3)


def _fuse(P, q, mag, acc, gate):
    """Joint vector update.  ``mag`` = (b, b^, var, a): measured, predicted, noise variance per axis and
    a = A(q^) r, the reference in the body frame (H = [[a x], 0] for a unit vector, b^ = a; with
    body-field states b^ = a + d and H = [[a x], 0, I]); ``acc`` = (b, b^, var) or None.  The
    accelerometer's normalised innovation above gate^2 scales its noise by the excess (a soft
    gate).  -> (P, q, bias correction, offset correction or [])."""
    bm, bhm, vm, am = mag
    N = P.shape[0]
    zm = [0.0] * (N - 3)
    mrows = [r + zm for r in _skew_rows(am)]
    if N == 9:
        for i in range(3):
            mrows[i][6 + i] = 1.0
    if acc is None:
        rows = mrows
        y = [bm[0] - bhm[0], bm[1] - bhm[1], bm[2] - bhm[2]]
        var = [vm, vm, vm]
    else:
        ba, bha, va = acc
        rows = [r + zm for r in _skew_rows(bha)] + mrows
        y = [ba[0] - bha[0], ba[1] - bha[1], ba[2] - bha[2], bm[0] - bhm[0], bm[1] - bhm[1], bm[2] - bhm[2]]
        var = [va, va, va, vm, vm, vm]
    Ha = np.array(rows)
    y = np.array(y)
    PHt = P @ Ha.T                                              # P H^T (N x m)
    S = Ha @ PHt
    S.flat[::len(var) + 1] += var
    if acc is not None and gate > 0.0:
        nis = _nis3(S[:3, :3].tolist(), y[:3].tolist())
        if nis > gate * gate:                                   # soft gate: inflate R_acc by the excess
            S.flat[0:15:7] += va * (nis / (gate * gate) - 1.0)
    K = np.linalg.solve(S, PHt.T).T
    dx = K @ y
    P = P - K @ PHt.T
    P = 0.5 * (P + P.T)
    d = dx.tolist()
    q = quat_mul_t((0.5 * d[0], 0.5 * d[1], 0.5 * d[2], 1.0), q)
    nq = 1.0 / math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    return P, (q[0] * nq, q[1] * nq, q[2] * nq, q[3] * nq), d[3:6], d[6:]


def _mon_add(m, T, b, r, var):
    """Add the NED residual A(q^)^T b - r to a monitor sum."""
    e = _rot_t(T, b)
    return (m[0] + e[0] - r[0], m[1] + e[1] - r[1], m[2] + e[2] - r[2], m[3] + var, m[4] + 1)


def _mon_bad(m, gate):
    if m[4] == 0:
        return False
    mean = math.sqrt(m[0] ** 2 + m[1] ** 2 + m[2] ** 2) / m[4]
    noise = math.sqrt(2.0 * m[3]) / m[4]                        # std of the mean (2-D)
    return mean > 2.0 * math.sin(0.5 * gate) + 3.0 * noise


def _update(p: MekfParams, s: MekfState, q, acc_sum, mag_sum, n, t_us, dt, quiet):
    """Covariance propagation over the interval dt and the measurement updates (numpy) -> fields of the new state."""
    # -- the gyro-only frame and the integrated specific force in it
    dq = quat_mul_t(q, (-s.q_then[0], -s.q_then[1], -s.q_then[2], s.q_then[3]))
    qg = quat_mul_t(dq, s.q_g)
    ng = 1.0 / math.sqrt(qg[0] ** 2 + qg[1] ** 2 + qg[2] ** 2 + qg[3] ** 2)
    qg = (qg[0] * ng, qg[1] * ng, qg[2] * ng, qg[3] * ng)
    Tg = dcm_t(qg)
    du = _rot_t(Tg, acc_sum)
    hist = s.c_hist
    c_last = hist[-1][1:] if hist else _ZERO3
    c_new = (t_us, c_last[0] + du[0], c_last[1] + du[1], c_last[2] + du[2])
    keep_us = (p.gps_delay_s + p.gps_timeout_s + 0.1) * 1e6
    i, cut = 0, t_us - keep_us
    while i < len(hist) and hist[i][0] < cut:
        i += 1
    hist = (hist[i:] if i else hist) + (c_new,)
    # -- propagate P over the interval: Phi = [[R, G], [0, I]], R = A(q_now) A(q_then)^T, G = -dt (I + R)/2
    T = dcm_t(q)
    A_now = np.array(T).reshape(3, 3)
    R = A_now @ np.array(dcm_t(s.q_then)).reshape(3, 3).T
    G = -0.5 * dt * (_I3 + R)
    P = s.P                                                     # Phi P Phi^T: the attitude rows, then columns
    N = P.shape[0]
    Pf = P.copy()
    Pf[:3] = R @ P[:3] + G @ P[3:6]
    Pf[:, :3] = Pf[:, :3] @ R.T + Pf[:, 3:6] @ G.T
    Pf.flat[0:3 * N:N + 1] += p.gyro_density ** 2 * dt
    Pf.flat[3 * N + 3:6 * N:N + 1] += p.bias_rw ** 2 * dt
    if N == 9:
        Pf.flat[6 * N + 6::N + 1] += p.ofs_rw ** 2 * dt
    gps_ok = s.gps_t_us >= 0 and (t_us - s.gps_t_us) * 1e-6 <= p.gps_timeout_s
    rm = p.mag_ref_i
    var_mag = p.mag_sigma ** 2 / n
    ofs = s.ofs
    if p.mag_field > 0.0:                                       # the mean field in |B| units; its direction
        m_vec = (mag_sum[0] / n, mag_sum[1] / n, mag_sum[2] / n)     # without the offset d
        b_mag, _ = _unit((m_vec[0] - ofs[0], m_vec[1] - ofs[1], m_vec[2] - ofs[2]))
    else:
        b_mag, _ = _unit(mag_sum)
        m_vec = b_mag
    if not s.aligned:
        # start-up / re-alignment: TRIAD of the averaged vectors (gravity from the latest GPS acceleration)
        ax, ay, az = s.a_n if gps_ok else _ZERO3
        r_acc, _ = _unit((-ax, -ay, G0 - az))
        b_acc, _ = _unit((-acc_sum[0], -acc_sum[1], -acc_sum[2]))
        try:
            q = triad_t(b_acc, b_mag, r_acc, rm)
        except ValueError:
            return dict(quat=q, P=_ro(Pf), aligned=False, quiet=quiet, c_hist=hist, q_g=qg)
        return dict(quat=q, P=_P0(p), aligned=True, inn_t=0.0, inn_bad=0, inn_acc=_MON0, inn_mag=_MON0,
                    quiet=True, t0_us=t_us, from_reset=False, c_hist=hist, q_g=qg)
    bias = s.bias
    inn_acc, inn_mag = s.inn_acc, s.inn_mag
    pend = s.gps_pend
    acc_meas = None
    # -- accelerometer
    if gps_ok:
        if pend is not None:
            t1, v1, t2, v2 = pend
            L = int(round(p.gps_delay_s * 1e6))
            c1, c2 = _c_at(hist, t1 - L), _c_at(hist, t2 - L)
            if c2 is not None or (hist and t2 - L < hist[0][0]):
                pend = None                                     # fused now, or too old to fuse
            if c1 is not None and c2 is not None:
                Tgd = (c2[0] - c1[0], c2[1] - c1[1], c2[2] - c1[2])
                u_b = _rot(Tg, Tgd)                             # into the current body frame
                tw = (t2 - t1) * 1e-6
                u_n = (v1[0] - v2[0], v1[1] - v2[1], G0 * tw - (v2[2] - v1[2]))     # g dt - dv
                r_acc, nr = _unit(u_n)
                b_acc, _ = _unit((-u_b[0], -u_b[1], -u_b[2]))
                var_acc = (p.accel_noise ** 2 * p.sample_dt * tw + 2.0 * p.gps_vel_sigma ** 2
                           + (p.comp_sigma * tw) ** 2) / (nr * nr)
                inn_acc = _mon_add(inn_acc, T, b_acc, r_acc, var_acc)
                acc_meas = (b_acc, _rot(T, r_acc), var_acc)
    elif s.gps_seen or not s.from_reset or (t_us - s.t0_us) * 1e-6 >= p.gps_timeout_s:
        # no GPS: against gravity (but not in the first gps_timeout_s after a reset, while GPS may
        # still come: a switch of EST_TYPE in a manoeuvre must not pull towards the thrust axis)
        pend = None
        b_acc, _ = _unit((-acc_sum[0], -acc_sum[1], -acc_sum[2]))
        sa = p.accel_sigma * p.nogps_factor
        var_acc = sa * sa / n
        if not s.gps_seen:                                      # GPS lost: the monitor ignores the accelerometer
            inn_acc = _mon_add(inn_acc, T, b_acc, G_REF_I, var_acc)
        acc_meas = (b_acc, _rot(T, G_REF_I), var_acc)
    # -- magnetometer
    inn_mag = _mon_add(inn_mag, T, b_mag, rm, var_mag)
    a_m = _rot(T, rm)
    Pf, q, db, dd = _fuse(Pf, q, (m_vec, (a_m[0] + ofs[0], a_m[1] + ofs[1], a_m[2] + ofs[2]), var_mag, a_m),
                          acc_meas, p.acc_gate_sigma)
    bias = (bias[0] + db[0], bias[1] + db[1], bias[2] + db[2])
    if dd:
        ofs = (ofs[0] + dd[0], ofs[1] + dd[1], ofs[2] + dd[2])
    # -- innovation monitor: re-align only after realign_n bad windows with no manoeuvre
    inn_t, inn_bad, aligned = s.inn_t + dt, s.inn_bad, True
    if inn_t >= p.realign_s:
        # GPS lost (seen, now stale): no re-alignment at all, the vehicle is probably flying
        bad = (quiet and (gps_ok or not s.gps_seen)
               and (_mon_bad(inn_acc, p.gate_acc_rad) or _mon_bad(inn_mag, p.gate_mag_rad)))
        inn_bad = inn_bad + 1 if bad else 0
        if inn_bad >= p.realign_n:                              # average align_s, then TRIAD; the bias
            aligned, inn_bad, bias = False, 0, _ZERO3           # has absorbed the large innovations: drop it
        inn_t, inn_acc, inn_mag, quiet = 0.0, _MON0, _MON0, True
    return dict(quat=q, bias=bias, P=_ro(Pf), aligned=aligned, inn_t=inn_t, inn_bad=inn_bad, inn_acc=inn_acc,
                inn_mag=inn_mag, quiet=quiet, gps_pend=pend, c_hist=hist, q_g=qg, ofs=ofs)


def mekf_step(p: MekfParams, s: MekfState, dt: float, gyro, accel, mag, t_us: int = -1) -> MekfState:
    """Pure step: propagate q with the bias-corrected gyro, accumulate, fuse every meas_period_s."""
    b = s.bias
    wx, wy, wz = gyro[0] - b[0], gyro[1] - b[1], gyro[2] - b[2]
    q = propagate_t(s.quat, wx, wy, wz, dt)                     # eq. (35) with E5, exact ZOH
    # rotate the accumulated vectors into the new body frame: v <- v - (w dt) x v
    dx, dy, dz = wx * dt, wy * dt, wz * dt
    ax, ay, az = s.acc_sum
    mx, my, mz = s.mag_sum
    ax, ay, az = ax - (dy * az - dz * ay), ay - (dz * ax - dx * az), az - (dx * ay - dy * ax)
    mx, my, mz = mx - (dy * mz - dz * my), my - (dz * mx - dx * mz), mz - (dx * my - dy * mx)
    mn = 1.0 / (p.mag_field if p.mag_field > 0.0 else math.sqrt(mag[0] ** 2 + mag[1] ** 2 + mag[2] ** 2))
    acc = (ax + accel[0] * dt, ay + accel[1] * dt, az + accel[2] * dt)     # sum of f dt (E13: g^B = -f)
    mg = (mx + mag[0] * mn, my + mag[1] * mn, mz + mag[2] * mn)
    n = s.n + 1
    t_int = s.t_int + dt
    if t_us < 0:
        t_us = (s.t_us if s.t_us >= 0 else 0) + int(round(dt * 1e6))
    quiet = s.quiet
    if quiet and wx * wx + wy * wy + wz * wz > p.quiet_rate * p.quiet_rate:
        quiet = False
    if t_int + 1e-9 >= (p.meas_period_s if s.aligned else p.align_s):
        f = _update(p, s, q, acc, mg, n, t_us, t_int, quiet)
        b = f.get("bias", b)
        q = f["quat"]
        return s._replace(q_then=q, t_int=0.0, acc_sum=_ZERO3, mag_sum=_ZERO3, n=0, t_us=t_us,
                          rates=(gyro[0] - b[0], gyro[1] - b[1], gyro[2] - b[2]), **f)
    return s._replace(quat=q, t_int=t_int, acc_sum=acc, mag_sum=mg, n=n, rates=(wx, wy, wz), t_us=t_us,
                      quiet=quiet)


def mekf_output(p: MekfParams, s: MekfState):
    q = s.quat
    if q[3] < 0.0:
        q = (-q[0], -q[1], -q[2], -q[3])
    return q, euler_t(q), s.rates, s.bias
