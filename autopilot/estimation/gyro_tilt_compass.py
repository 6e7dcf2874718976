"""Estimator 6: the gyro-compensated tilt sensor and compass (Sec. IV.B, eqs. 40-47), the report's flown one.

The tilt sensor estimates the third column of T_IB, l = (l13, l23, l33) = gravity
direction in body axes, as a complementary filter of the gyro-propagated value and
the accelerometer; the compass blends the gyro-propagated heading with eq. (15).
As corrected by the errata:

    l~ = -f / |f|                                        (40) with E13: g^B = -f
    l^ = (I + dt M(w)) l[k],  M = [[0, r, -q], [-r, 0, p], [q, -p, 0]]   (41) E7: +, from eq. (36)
    l[k+1] = normalise(a l~ + (1 - a) l^)                (42) E8: the MEASUREMENT l~ enters
    theta = asin(-l13),  phi = atan2(l23, l33)           (43)-(44) E9: as eqs. (9)-(10)
    psi~ = atan2(-m_YM, m_XM)  (eq. 13 at the new phi, theta)   (45)
    psi^ = psi[k] + dt (q s_phi + r c_phi) / c_theta  (at phi[k], theta[k])   (46) E10
    psi[k+1] = wrap(psi^ + a wrap(psi~ - psi^))           (47) E11
    yaw (true) = psi + D                                  E12

Gain: the report's alpha = 0.02 is a PER-STEP gain.  We keep its time constant,
tau = -dt / ln(1 - alpha) = 0.495 s at the study's 100 Hz, and use
a = 1 - exp(-dt / tau) with the actual dt (0.0167 at the autopilot's 120 Hz).
``alpha=`` may be given instead of ``tau_s``; it is then read at ``rate_hz``.
The gyro passes the report's 0.075 s lag first (Sec. IV.C); ``gyro_tau_s=0`` removes it.
"""
from __future__ import annotations

import functools
import math
from typing import NamedTuple

from .estimator import Estimator
from .prefilter import GYRO_TAU_S, lag_gain
from .rotations import dcm_t, euler_t, euler_to_quat_t
from .types import EST_TYPE

__all__ = ["GtcParams", "GtcState", "gtc_init", "gtc_step", "gtc_output", "GyroTiltCompass",
           "REPORT_ALPHA", "REPORT_RATE_HZ", "tau_from_alpha"]

REPORT_ALPHA = 0.02          # Sec. IV.C
REPORT_RATE_HZ = 100.0       # the rate we read the report's per-step gains at (it gives none; errata note)
TWO_PI = 2.0 * math.pi


def tau_from_alpha(alpha: float, rate_hz: float) -> float:
    """Time constant of a per-step blend gain alpha at rate_hz: tau = -1 / (rate_hz ln(1 - alpha))."""
    if not (0.0 < alpha < 1.0):
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    return -1.0 / (rate_hz * math.log(1.0 - alpha))


class GtcParams(NamedTuple):
    tau_s: float                 # complementary time constant (alpha)
    gyro_tau_s: float            # gyro prefilter
    accel_tau_s: float           # optional accelerometer prefilter (0: none, the report's Sec. IV.B)
    mag_tau_s: float
    declination_rad: float


class GtcState(NamedTuple):
    l: tuple[float, float, float]          # (l13, l23, l33)
    psi_mag: float                          # magnetic heading (rad)
    gyro: tuple[float, float, float]        # prefiltered rates
    accel: tuple[float, float, float]
    mag: tuple[float, float, float]
    # (phi, theta, cos phi, sin phi, cos theta) of l: eqs. (43)-(44), kept for eq. (46) and the output
    tilt: tuple[float, float, float, float, float] | None = None


def _tilt(l):
    """(phi, theta, cos phi, sin phi, cos theta) of l by eqs. (43)-(44) (E9)."""
    phi, theta = math.atan2(l[1], l[2]), math.asin(max(-1.0, min(1.0, -l[0])))
    return phi, theta, math.cos(phi), math.sin(phi), math.cos(theta)


def _compass(phi, theta, m):
    return _compass_t(math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta), m)


def _compass_t(cf, sf, ct, st, m):
    """Eq. (45) from the cosines and sines of phi and theta."""
    mxm = ct * m[0] + sf * st * m[1] + cf * st * m[2]          # eq. (13)
    mym = cf * m[1] - sf * m[2]
    return math.atan2(-mym, mxm)                               # eq. (45) = (15)


def gtc_init(p: GtcParams, gyro, accel, mag, reset=None) -> GtcState:
    if reset is not None:
        q, _ = reset
        T = dcm_t(q)
        phi, theta, psi = euler_t(q)
        l = (T[2], T[5], T[8])
        return GtcState(l, math.remainder(psi - p.declination_rad, TWO_PI), gyro, accel, mag, _tilt(l))
    n = math.sqrt(accel[0] ** 2 + accel[1] ** 2 + accel[2] ** 2)
    l = (-accel[0] / n, -accel[1] / n, -accel[2] / n)            # (40), E13
    tilt = _tilt(l)
    return GtcState(l, _compass(tilt[0], tilt[1], mag), gyro, accel, mag, tilt)


_new = tuple.__new__


@functools.lru_cache(maxsize=16)
def _gains(dt: float, gyro_tau_s: float, tau_s: float) -> tuple[float, float]:
    """The gyro prefilter's gain and alpha for this dt (same tau at any rate); at a steady rate dt takes
    one or two values, so they are worked out once."""
    return lag_gain(dt, gyro_tau_s), 1.0 - math.exp(-dt / tau_s)


def gtc_step(p: GtcParams, s: GtcState, dt: float, gyro, accel, mag) -> GtcState:
    """Pure step of eqs. (40)-(47) as corrected (E7-E13)."""
    ag, a = _gains(dt, p.gyro_tau_s, p.tau_s)
    g0, g1, g2 = s.gyro
    w = (g0 + ag * (gyro[0] - g0), g1 + ag * (gyro[1] - g1), g2 + ag * (gyro[2] - g2))
    if p.accel_tau_s > 0.0:
        aa = lag_gain(dt, p.accel_tau_s)
        sa = s.accel
        f = (sa[0] + aa * (accel[0] - sa[0]), sa[1] + aa * (accel[1] - sa[1]), sa[2] + aa * (accel[2] - sa[2]))
    else:
        f = accel
    if p.mag_tau_s > 0.0:
        am = lag_gain(dt, p.mag_tau_s)
        sm = s.mag
        m = (sm[0] + am * (mag[0] - sm[0]), sm[1] + am * (mag[1] - sm[1]), sm[2] + am * (mag[2] - sm[2]))
    else:
        m = mag
    pr, qr, rr = w
    l1, l2, l3 = s.l
    _, _, cf_k, sf_k, ct = s.tilt or _tilt(s.l)                # cos phi, sin phi, cos theta at step k, eq. (46)
    # (41) with E7: l^ = (I + dt M) l
    h1 = l1 + dt * (rr * l2 - qr * l3)
    h2 = l2 + dt * (-rr * l1 + pr * l3)
    h3 = l3 + dt * (qr * l1 - pr * l2)
    # (40) with E13: l~ = -f/|f|
    fn = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
    t1, t2, t3 = -f[0] / fn, -f[1] / fn, -f[2] / fn
    # (42) with E8: blend measured and propagated, renormalise
    n1, n2, n3 = a * t1 + (1.0 - a) * h1, a * t2 + (1.0 - a) * h2, a * t3 + (1.0 - a) * h3
    k = 1.0 / math.sqrt(n1 * n1 + n2 * n2 + n3 * n3)
    n1, n2, n3 = n1 * k, n2 * k, n3 * k
    x = -n1 if -n1 < 1.0 else 1.0                              # max(-1, min(1, -n1)), NaN included
    theta = math.asin(x if x > -1.0 else -1.0)                # (43) with E9
    phi = math.atan2(n2, n3)                                   # (44) with E9
    cf, sf, cth = math.cos(phi), math.sin(phi), math.cos(theta)
    psi_m = _compass_t(cf, sf, cth, math.sin(theta), m)        # (45)
    if abs(ct) < 1e-6:
        ct = 1e-6 if ct >= 0.0 else -1e-6
    psi_h = s.psi_mag + dt * (qr * sf_k + rr * cf_k) / ct     # (46) with E10
    psi = psi_h + a * math.remainder(psi_m - psi_h, TWO_PI)   # (47) with E11
    psi = math.remainder(psi, TWO_PI)
    return _new(GtcState, ((n1, n2, n3), psi, w, f, m, (phi, theta, cf, sf, cth)))   # GtcState(...), no frame


def gtc_output(p: GtcParams, s: GtcState):
    phi, theta, _, _, _ = s.tilt or _tilt(s.l)
    psi = math.remainder(s.psi_mag + p.declination_rad, TWO_PI)   # E12: true heading
    return euler_to_quat_t(phi, theta, psi), (phi, theta, psi), s.gyro, (0.0, 0.0, 0.0)


class GyroTiltCompass(Estimator):
    """EST_TYPE.GYRO_TILT_COMPASS, the autopilot's default.

    Keyword gains: ``tau_s`` (0.495 s = the report's alpha 0.02 at 100 Hz) or ``alpha`` (per step at
    ``rate_hz``); ``gyro_tau_s`` (0.075 s); ``accel_tau_s``, ``mag_tau_s`` (0: none).
    """

    __slots__ = ()
    est_type = EST_TYPE.GYRO_TILT_COMPASS

    def __init__(self, *, rate_hz: float, declination_rad: float = 0.0, mag_ref_ned=None,
                 tau_s: float | None = None, alpha: float | None = None, gyro_tau_s: float = GYRO_TAU_S,
                 accel_tau_s: float = 0.0, mag_tau_s: float = 0.0, max_dt_s: float | None = None):
        if tau_s is not None and alpha is not None:
            raise ValueError("give tau_s or alpha, not both")
        if alpha is not None:
            tau_s = tau_from_alpha(alpha, rate_hz)
        elif tau_s is None:
            tau_s = tau_from_alpha(REPORT_ALPHA, REPORT_RATE_HZ)
        if not (tau_s > 0.0 and math.isfinite(tau_s)):
            raise ValueError(f"tau_s must be positive, got {tau_s}")
        for name, v in (("gyro_tau_s", gyro_tau_s), ("accel_tau_s", accel_tau_s), ("mag_tau_s", mag_tau_s)):
            if not (v >= 0.0 and math.isfinite(v)):
                raise ValueError(f"{name} must be finite and >= 0, got {v}")
        super().__init__(GtcParams(float(tau_s), float(gyro_tau_s), float(accel_tau_s), float(mag_tau_s),
                                   float(declination_rad)), rate_hz=rate_hz, max_dt_s=max_dt_s)

    _init = staticmethod(gtc_init)
    _step = staticmethod(gtc_step)
    _output = staticmethod(gtc_output)
