"""The ``Estimator`` shell shared by every EST_TYPE: input checks, the clock, the last good state.

Each estimator module supplies three pure functions over an immutable state
(a NamedTuple): ``init(params, gyro, accel, mag) -> state``,
``step(params, state, dt_s, gyro, accel, mag) -> state`` and
``output(params, state) -> (quat, euler, rates, bias)``; the classes here only
hold ``params`` and ``state`` and commit a new state when a step succeeds.

Bad samples (a NaN/inf component, a zero accelerometer or magnetometer vector,
a time that does not increase, or a step that fails) are skipped: the last good
state is kept and the estimate is returned with ``valid=False``.  ``update``
never raises and never returns NaN.  dt is clamped to ``max_dt_s`` after a gap.
"""
from __future__ import annotations

import math

from .types import EST_NAMES, AttitudeEstimate, EST_TYPE

__all__ = ["Estimator"]

_ZERO3 = (0.0, 0.0, 0.0)
_ID = (0.0, 0.0, 0.0, 1.0)
_new = tuple.__new__          # AttitudeEstimate(...) without the NamedTuple's Python __new__ (every sample)


def _vec3(v, nonzero: bool):
    """3 finite floats, or None."""
    try:
        x, y, z = v
        if not (type(x) is float and type(y) is float and type(z) is float):
            x, y, z = float(x), float(y), float(z)
    except (TypeError, ValueError):
        return None
    n2 = x * x + y * y + z * z
    if not (n2 - n2 == 0.0):                     # NaN or inf (or overflow)
        return None
    if nonzero and n2 < 1e-24:
        return None
    return (x, y, z)


def _floats3(g, a, m) -> bool:
    """The common case of :func:`_vec3` for three tuples at once: 3 floats each, finite, ``a`` and ``m`` not zero."""
    if not (len(g) == 3 and len(a) == 3 and len(m) == 3):
        return False
    g0, g1, g2 = g
    a0, a1, a2 = a
    m0, m1, m2 = m
    F = float
    if not (type(g0) is F and type(g1) is F and type(g2) is F and type(a0) is F and type(a1) is F
            and type(a2) is F and type(m0) is F and type(m1) is F and type(m2) is F):
        return False
    ng = g0 * g0 + g1 * g1 + g2 * g2
    na = a0 * a0 + a1 * a1 + a2 * a2
    nm = m0 * m0 + m1 * m1 + m2 * m2
    return (ng - ng == 0.0 and na - na == 0.0 and nm - nm == 0.0) and na >= 1e-24 and nm >= 1e-24


def _finite_tuple(t):
    for v in t:
        if not (v - v == 0.0):
            return False
    return True


class Estimator:
    """Base of every estimator: ``update`` per IMU sample, ``update_gps_velocity``, ``reset``.

    Subclasses set ``est_type`` and the pure functions ``_init``, ``_step``, ``_output``
    (static methods taking ``params`` first) and ``_from_quat`` (state from a given attitude).
    """

    est_type: EST_TYPE
    __slots__ = ("params", "state", "rate_hz", "max_dt_s", "_t_us", "_last", "_pending_reset")

    def __init__(self, params, *, rate_hz: float, max_dt_s: float | None = None):
        if not (rate_hz > 0.0 and math.isfinite(rate_hz)):
            raise ValueError(f"rate_hz must be positive, got {rate_hz}")
        self.params = params
        self.rate_hz = float(rate_hz)
        self.max_dt_s = float(max_dt_s) if max_dt_s is not None else max(0.1, 5.0 / rate_hz)
        self.state = None
        self._t_us: int | None = None
        self._last = AttitudeEstimate(0, _ID, _ZERO3, _ZERO3, _ZERO3, False)
        self._pending_reset = None

    @property
    def name(self) -> str:
        return EST_NAMES[self.est_type]

    # -- the contract -----------------------------------------------------------------------
    def update(self, t_us: int, gyro_b_rad_s, accel_b_m_s2, mag_b) -> AttitudeEstimate:
        """One IMU sample -> estimate.  accel = specific force (level at rest (0, 0, -9.81)); mag any unit."""
        if type(t_us) is int:
            t = t_us
        else:
            try:
                t = int(t_us)
            except (TypeError, ValueError, OverflowError):
                return self._invalid(self._last.t_us)
        g, a, m = gyro_b_rad_s, accel_b_m_s2, mag_b
        if not (type(g) is tuple and type(a) is tuple and type(m) is tuple and _floats3(g, a, m)):
            g = _vec3(g, False)                  # anything but 3 tuples of 3 finite floats: checked one by one
            a = _vec3(a, True)
            m = _vec3(m, True)
            if g is None or a is None or m is None:
                return self._invalid(t)
        if self._t_us is None:
            dt = 1.0 / self.rate_hz
        else:
            dt = (t - self._t_us) * 1e-6
            if dt <= 0.0:
                return self._invalid(t)
            if dt > self.max_dt_s:
                dt = self.max_dt_s
        p = self.params
        try:
            if self.state is None:
                st = self._init(p, g, a, m, self._pending_reset)
            else:
                st = self._step(p, self.state, dt, g, a, m)
            quat, euler, rates, bias = self._output(p, st)
        except (ValueError, ZeroDivisionError, OverflowError, ArithmeticError):
            return self._invalid(t)
        chk = sum(quat) + sum(euler) + sum(rates) + sum(bias)          # NaN/inf anywhere -> NaN here
        if not (chk - chk == 0.0):
            return self._invalid(t)
        self.state = st
        self._t_us = t
        self._pending_reset = None
        est = _new(AttitudeEstimate, (t, quat, euler, rates, bias, True))
        self._last = est
        return est

    def update_gps_velocity(self, t_us: int, vel_n_m_s) -> None:
        """GPS velocity (NED, m/s, 4-5 Hz).  Used by the MEKF for acceleration compensation; a no-op here."""
        return None

    def reset(self, quat, gyro_bias_b_rad_s=(0.0, 0.0, 0.0)) -> None:
        """Start from a given attitude (scalar-last, T_IB = A(q)) and gyro bias: a jolt-free EST_TYPE switch.

        The prefilters restart on the next sample; the time base is kept.
        """
        q = _vec4_unit(quat)
        b = _vec3(gyro_bias_b_rad_s, False)
        if q is None or b is None:
            raise ValueError("reset: quat must be 4 finite numbers, not all zero, and bias 3 finite numbers")
        self._pending_reset = (q, b)
        self.state = None
        self._last = AttitudeEstimate(self._last.t_us, q, self._euler_of(q), _ZERO3, b, False)

    @property
    def last(self) -> AttitudeEstimate:
        """The last estimate returned (valid or not)."""
        return self._last

    # -- helpers ----------------------------------------------------------------------------
    def _invalid(self, t) -> AttitudeEstimate:
        e = self._last
        est = AttitudeEstimate(int(t), e.quat, e.euler_rad, e.rates_b_rad_s, e.gyro_bias_b_rad_s, False)
        self._last = est
        return est

    def _euler_of(self, q):
        from .rotations import euler_t
        return euler_t(q)


def _vec4_unit(q):
    try:
        x, y, z, w = (float(v) for v in q)
    except (TypeError, ValueError):
        return None
    n2 = x * x + y * y + z * z + w * w
    if not (n2 - n2 == 0.0) or n2 < 1e-24:
        return None
    n = math.sqrt(n2)
    return (x / n, y / n, z / n, w / n)
