"""Horizontal inertial navigation: accelerometer dead reckoning corrected by delayed GPS fixes.

Beyond the report (whose Fig. 15 filter differentiates or reads the GPS directly): the
third-order complementary filter of mature autopilots (ArduPilot's AP_InertialNav is the
model), per NED horizontal axis (north, east):

* **propagation**, every IMU sample (120 Hz): the specific force is rotated to NED with the
  attitude estimate's quaternion (T_IB = A(q) maps NED -> FRD, so ``f_ned = T_IB^T f_b``),
  gravity ``(0, 0, 9.80665)`` is added, and with the estimated acceleration correction ``b``

      a = f_ned + g + b,    p += v dt + a dt^2 / 2,    v += a dt

  The state is kept in a short history ring (time, position, velocity).

* **correction**, at each GPS fix: the fix describes the vehicle ``latency_s`` ago
  (INS_GPS_DELAY), so the residuals are taken against the state in the ring at that time,

      e_p = p_gps - p(t - L),   e_v = v_gps - v(t - L)

  and, with T the time since the previous fix, the corrections

      dp = k1 T e_p,   dv = k2 T e_p + kv T e_v,   db = k3 T e_p + kb T e_v

  with ``k1, k2, k3 = 3/tau, 3/tau^2, 1/tau^3`` (tau = INS_TC_POS: the position loop's
  three coincident poles) and ``kv, kb = 2/tau_v, 1/tau_v^2`` (tau_v = INS_TC_VEL, a
  critically damped velocity/bias loop on the receiver's Doppler velocity; 0 = position
  only, the AP_InertialNav filter as such).  The corrections apply at ``t - L`` and are
  carried forward exactly (the propagation is linear in p, v, b): to every ring entry
  ``s`` seconds younger, ``p += dp + dv s + db s^2/2``, ``v += dv + db s``, and to the
  current state likewise, so the next fix compares against a consistent history.  A fix
  reads one ring entry, so the ring's entries take their corrections when read: each
  correction is kept with the entries it applies to (those already in the ring) and added
  to the entry a fix reads, in order, by the same operations as if every entry had been
  updated at once (bit for bit: tests/estimation/test_inertial_nav.py).

* **resets**: on the first fix (position extrapolated over the latency with the fix's
  velocity), after ``GPS_TIMEOUT_S`` without a fix, and on a glitch (position residual
  beyond ``glitch_m``, INS_GLITCH_M, or a velocity residual beyond ``glitch_vel_m_s``).

Bad inputs are skipped and never reach the state: a non-finite or out-of-range
accelerometer sample or quaternion propagates with the last good NED acceleration, a
non-increasing time is ignored, a non-finite fix is dropped.  Pure: no I/O, no clock.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

__all__ = ["InertialNav", "InsGains", "GRAVITY_M_S2", "ACCEL_MAX_M_S2", "GPS_TIMEOUT_S"]

GRAVITY_M_S2 = 9.80665
ACCEL_MAX_M_S2 = 16.0 * GRAVITY_M_S2     # beyond the range of any MEMS accelerometer: a bad sample
GPS_TIMEOUT_S = 1.5                      # no fix for this long: invalid, the next fix resets
MAX_DT_S = 0.1                           # a gap in the IMU samples is bridged with at most this step
HISTORY_MARGIN_S = 0.3                   # the ring keeps latency + this
ACCEL_MAX_M_S2_SQ = ACCEL_MAX_M_S2 ** 2


@dataclass(frozen=True, slots=True)
class InsGains:
    """Time constants and limits (parameters INS_*)."""
    tc_pos_s: float = 10.0        # INS_TC_POS: position loop time constant (k1, k2, k3)
    tc_vel_s: float = 0.8         # INS_TC_VEL: velocity loop time constant (0 = no velocity fusion)
    latency_s: float = 0.2        # INS_GPS_DELAY: age of a fix when it arrives
    glitch_m: float = 10.0        # INS_GLITCH_M: a larger position residual resets the filter
    glitch_vel_m_s: float = 5.0   # a larger velocity residual resets the filter
    bias_max_m_s2: float = 3.0    # limit of the acceleration correction (3 m/s^2 ~ 17 deg of tilt error)
    acc_tau_s: float = 1.0        # INS_ACC_TAU: body-frame specific-force low-pass before the rotation (0 = off)

    @staticmethod
    def from_params(p) -> "InsGains":
        """From a parameter mapping (the INS_* names); missing names keep the defaults."""
        d = InsGains()
        get = (lambda k, v: float(p[k]) if k in p else v)
        return InsGains(tc_pos_s=get("INS_TC_POS", d.tc_pos_s), tc_vel_s=get("INS_TC_VEL", d.tc_vel_s),
                        latency_s=get("INS_GPS_DELAY", d.latency_s), glitch_m=get("INS_GLITCH_M", d.glitch_m),
                        glitch_vel_m_s=d.glitch_vel_m_s, bias_max_m_s2=d.bias_max_m_s2,
                        acc_tau_s=get("INS_ACC_TAU", d.acc_tau_s))


def _finite(*xs: float) -> bool:
    for x in xs:
        if not (x - x == 0.0):
            return False
    return True


def _floats(v, n: int):
    """n finite floats from a sequence, or None."""
    if type(v) is tuple and len(v) == n:             # the per-sample case: no conversion, no copy
        for x in v:
            if type(x) is not float:
                break
        else:
            return v if _finite(*v) else None
    try:
        out = tuple(float(v[i]) for i in range(n))
    except (TypeError, ValueError, IndexError):
        return None
    return out if _finite(*out) else None


class InertialNav:
    """See the module docstring.  ``pos_ne`` / ``vel_ne`` are None until the first fix and after a timeout."""

    def __init__(self, gains: InsGains | None = None):
        self.gains = gains or InsGains()      # (a property: the ring's keep time follows it)
        self.t_us: int | None = None          # time of the current state (last propagation or reset)
        self.t_fix_us: int | None = None      # arrival time of the last accepted fix
        self.initialized = False
        self.p = [0.0, 0.0]
        self.v = [0.0, 0.0]
        self.b = [0.0, 0.0]                   # acceleration correction, NED north/east
        self.a_ned = (0.0, 0.0, 0.0)          # last good f_ned + g (before the correction)
        self.hist: deque = deque()            # (t_us, pn, pe, vn, ve), as pushed: corrections not applied
        self._first = 0                       # serial number of hist[0] (one per push)
        self._pending: list = []              # corrections not yet applied: (entries before serial, th, dp, dv, db)
        self.resets = 0
        self.glitches = 0
        self.skipped = 0
        self.residual = (0.0, 0.0, 0.0, 0.0)  # last (e_pn, e_pe, e_vn, e_ve)
        self._f_lp = None                     # low-passed specific force (INS_ACC_TAU)
        self._dt = 1.0 / 120.0                # the last propagation step

    # ------------------------------------------------------------------ configuration
    def configure(self, gains: InsGains) -> None:
        self.gains = gains

    @property
    def gains(self) -> InsGains:
        return self._g

    @gains.setter
    def gains(self, gains: InsGains) -> None:
        self._g = gains
        self._keep_us = (max(gains.latency_s, 0.0) + HISTORY_MARGIN_S) * 1e6    # the ring's span (_push)

    # ------------------------------------------------------------------ outputs
    def valid_at(self, t_us: int) -> bool:
        return (self.initialized and self.t_fix_us is not None
                and t_us - self.t_fix_us < GPS_TIMEOUT_S * 1e6)

    @property
    def pos_ne(self) -> tuple[float, float] | None:
        return (self.p[0], self.p[1]) if self.initialized else None

    @property
    def vel_ne(self) -> tuple[float, float] | None:
        return (self.v[0], self.v[1]) if self.initialized else None

    @property
    def accel_corr_ne(self) -> tuple[float, float]:
        return (self.b[0], self.b[1])

    # ------------------------------------------------------------------ propagation
    def propagate(self, t_us: int, accel_b_m_s2, quat_xyzw) -> bool:
        """One IMU sample: specific force (FRD, m/s^2) and the attitude (scalar-last, T_IB = A(q)).

        Returns False when the sample was bad (the last good NED acceleration was used) or the
        time did not increase (nothing done).
        """
        t_us = int(t_us)
        if self.t_us is None:
            self.t_us = t_us
            self._accel(accel_b_m_s2, quat_xyzw)
            return True
        dt = (t_us - self.t_us) * 1e-6
        if not dt > 0.0:
            self.skipped += 1
            return False
        dt = min(dt, MAX_DT_S)
        self._dt = dt
        good = self._accel(accel_b_m_s2, quat_xyzw)
        self.t_us = t_us
        if not self.initialized:
            return good
        a, b, p, v = self.a_ned, self.b, self.p, self.v
        an = a[0] + b[0]
        ae = a[1] + b[1]
        p[0] += v[0] * dt + 0.5 * an * dt * dt
        p[1] += v[1] * dt + 0.5 * ae * dt * dt
        v[0] += an * dt
        v[1] += ae * dt
        self._push()
        return good

    def _accel(self, accel_b, quat) -> bool:
        """f_ned + g from this sample into ``a_ned``; False (a_ned kept) when either input is bad."""
        # the per-sample case first: tuples of finite floats (the sample's and the estimate's), taken as they are
        if type(accel_b) is tuple and type(quat) is tuple and len(accel_b) == 3 and len(quat) == 4:
            fx, fy, fz = f = accel_b
            x, y, z, w = quat
            if not (type(fx) is float and type(fy) is float and type(fz) is float and type(x) is float
                    and type(y) is float and type(z) is float and type(w) is float
                    and fx - fx == 0.0 and fy - fy == 0.0 and fz - fz == 0.0
                    and x - x == 0.0 and y - y == 0.0 and z - z == 0.0 and w - w == 0.0):
                f = _floats(accel_b, 3)
                q = _floats(quat, 4)
                if f is None or q is None:
                    self.skipped += 1
                    return False
                x, y, z, w = q
        else:
            f = _floats(accel_b, 3) if accel_b is not None else None
            q = _floats(quat, 4) if quat is not None else None
            if f is None or q is None:
                self.skipped += 1
                return False
            x, y, z, w = q
        if f[0] * f[0] + f[1] * f[1] + f[2] * f[2] > ACCEL_MAX_M_S2_SQ:
            self.skipped += 1
            return False
        n2 = x * x + y * y + z * z + w * w
        if n2 < 1e-12:
            self.skipped += 1
            return False
        s = 1.0 / n2                      # A(q) of a non-unit q, normalised
        # columns of T_IB = A(q) (rows of T_IB^T = R_body_to_ned), eq. (19) with erratum E2
        t11 = (w * w - y * y - z * z + x * x) * s
        t12 = 2.0 * (x * y + w * z) * s
        t13 = 2.0 * (x * z - w * y) * s
        t21 = 2.0 * (x * y - w * z) * s
        t22 = (w * w - x * x - z * z + y * y) * s
        t23 = 2.0 * (y * z + w * x) * s
        t31 = 2.0 * (x * z + w * y) * s
        t32 = 2.0 * (y * z - w * x) * s
        t33 = (w * w - x * x - y * y + z * z) * s
        fx, fy, fz = f
        tau = self._g.acc_tau_s
        if tau > 0.0:
            if self._f_lp is None:
                self._f_lp = f
            else:
                k = min(1.0, self._dt / tau)
                lp = self._f_lp
                fx, fy, fz = lp[0] + k * (fx - lp[0]), lp[1] + k * (fy - lp[1]), lp[2] + k * (fz - lp[2])
                self._f_lp = (fx, fy, fz)
        self.a_ned = (t11 * fx + t21 * fy + t31 * fz,
                      t12 * fx + t22 * fy + t32 * fz,
                      t13 * fx + t23 * fy + t33 * fz + GRAVITY_M_S2)
        return True

    def _push(self) -> None:
        h = self.hist
        t, p, v, keep_us = self.t_us, self.p, self.v, self._keep_us
        h.append((t, p[0], p[1], v[0], v[1]))
        while len(h) > 2 and t - h[0][0] > keep_us:
            h.popleft()
            self._first += 1
        pend = self._pending
        while pend and pend[0][0] <= self._first:          # it applies to no entry left in the ring
            del pend[0]

    # ------------------------------------------------------------------ correction
    def reset(self, t_us: int, pos_ne, vel_ne=None) -> None:
        """Start from a fix: position extrapolated over the latency with the fix's velocity."""
        vel = (0.0, 0.0) if vel_ne is None else (float(vel_ne[0]), float(vel_ne[1]))
        now = int(t_us) if self.t_us is None else max(int(self.t_us), int(t_us))
        age = max(0.0, self.gains.latency_s + (now - int(t_us)) * 1e-6)
        self.p = [float(pos_ne[0]) + vel[0] * age, float(pos_ne[1]) + vel[1] * age]
        self.v = [vel[0], vel[1]]
        self.b = [0.0, 0.0]
        self.t_us = now
        self.t_fix_us = int(t_us)
        self.hist.clear()
        self._pending.clear()
        self.initialized = True
        self.resets += 1
        self._push()

    def correct(self, t_us: int, pos_ne, vel_ne=None) -> bool:
        """A GPS fix arriving at ``t_us`` (local NED north/east m, velocity m/s or None).

        Returns True when the fix was used (a correction or a reset), False when it was dropped.
        """
        pos = _floats(pos_ne, 2) if pos_ne is not None else None
        if pos is None:
            return False
        vel = _floats(vel_ne, 2) if vel_ne is not None else None
        t_us = int(t_us)
        g = self.gains
        if self.initialized and self.t_fix_us is not None and t_us <= self.t_fix_us:
            return False                      # an old or repeated fix
        if not self.valid_at(t_us):
            self.reset(t_us, pos, vel)        # the first fix, or the first after a timeout
            return True
        T = min(max((t_us - self.t_fix_us) * 1e-6, 1e-3), 1.0)
        self.t_fix_us = t_us
        th, pn, pe, vn, ve = self._at(t_us - g.latency_s * 1e6)
        ep = (pos[0] - pn, pos[1] - pe)
        ev = (0.0, 0.0) if vel is None else (vel[0] - vn, vel[1] - ve)
        self.residual = (ep[0], ep[1], ev[0], ev[1])
        if math.hypot(*ep) > g.glitch_m or math.hypot(*ev) > g.glitch_vel_m_s:
            self.glitches += 1
            self.reset(t_us, pos, vel)
            return True
        k1, k2, k3, kv, kb = self._gains(vel is not None)
        # per-fix gains above 1 would overshoot: a fix never moves the state past itself
        c1 = min(k1 * T, 1.0)
        cv = min(kv * T, 1.0)
        dp = [c1 * ep[i] for i in (0, 1)]
        dv = [k2 * T * ep[i] + cv * ev[i] for i in (0, 1)]
        db = [k3 * T * ep[i] + kb * T * ev[i] for i in (0, 1)]
        for i in (0, 1):
            nb = max(-g.bias_max_m_s2, min(g.bias_max_m_s2, self.b[i] + db[i]))
            db[i] = nb - self.b[i]
            self.b[i] = nb
        # carried forward from t - L to every younger ring entry (when read: _at) and to now (linear propagation)
        self._pending.append((self._first + len(self.hist), th, dp, dv, db))
        s = max(0.0, (self.t_us - th) * 1e-6)
        for i in (0, 1):
            self.p[i] += dp[i] + dv[i] * s + 0.5 * db[i] * s * s
            self.v[i] += dv[i] + db[i] * s
        return True

    def _gains(self, with_vel: bool) -> tuple[float, float, float, float, float]:
        g = self.gains
        tau = max(g.tc_pos_s, 1e-3)
        k1, k2, k3 = 3.0 / tau, 3.0 / tau ** 2, 1.0 / tau ** 3
        if with_vel and g.tc_vel_s > 0.0:
            kv, kb = 2.0 / g.tc_vel_s, 1.0 / g.tc_vel_s ** 2
        else:
            kv = kb = 0.0
        return k1, k2, k3, kv, kb

    def _at(self, t_us: float) -> tuple:
        """The ring entry closest to ``t_us`` (the oldest one if the ring does not reach back), corrected."""
        h = self.hist
        i = 0
        best = h[0][0]
        for j, e in enumerate(h):
            if abs(e[0] - t_us) < abs(best - t_us):
                i, best = j, e[0]
            elif e[0] > t_us:
                break
        return self._corrected(i)

    def _corrected(self, i: int) -> tuple:
        """Ring entry ``i`` with the corrections made since it was pushed, in order."""
        tj, a, b_, c, d = self.hist[i]
        serial = self._first + i
        for upto, th, dp, dv, db in self._pending:
            if serial < upto:
                s = max(0.0, (tj - th) * 1e-6)
                a, b_ = a + dp[0] + dv[0] * s + 0.5 * db[0] * s * s, b_ + dp[1] + dv[1] * s + 0.5 * db[1] * s * s
                c, d = c + dv[0] + db[0] * s, d + dv[1] + db[1] * s
        return tj, a, b_, c, d
