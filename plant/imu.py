"""The inertial sensors as hardware: sampled at >= 1 kHz through an anti-alias low-pass, averaged to the HIL rate.

Inside one HIL period of length dt the sensor takes ``N = ceil(1000 Hz * dt)``
samples (1080 Hz at 120 Hz, 1000 Hz at 200 Hz).  Each sub-sample is the truth
(linearly interpolated between the previous and the current sample time) plus
rotor-locked vibration plus a white floor (the noise density times
sqrt(f_internal / 2)); it passes the sensor's anti-alias low-pass (Butterworth,
order and corner per profile: an RC pole on a 2008 analogue ADXL330 / ADXRS300,
a digital low-pass on a current MEMS), and the HIL value is the mean of the
filtered sub-samples, as a delta-v / delta-angle IMU reports it.

The filter and the average are linear, so for a block of N inputs ``U`` and the
filter state ``x`` one matrix gives both the block mean and the next state::

    [mean; x'] = W @ [x; U]          (W is (1 + n) x (n + N), built once)

which makes the whole 1 kHz chain two small numpy products per HIL sample.

Vibration (amplitudes at nominal rotor speed, scaled with (Omega/Omega_nom)^2):
main-rotor 1/rev (x, y: imbalance), 2/rev (z, and a little x, y: the two-blade
thrust ripple), tail rotor at TR_GEAR/rev (y, z).  The rotor azimuth comes from
the simulated rotor speed, so the governor's droop and jitter move and smear
the lines.  Gyro: the same harmonics (rad/s) plus g-sensitivity (rate error per
m/s^2 of specific force, vibration included) and a bias random walk; accelerometer:
a constant bias per axis drawn from the seed.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import signal

from plant.params import SensorProfile

IMU_INTERNAL_HZ = 1000.0
_ROWS = 4096          # sub-sample noise rows drawn at a time


def block_filter_matrix(order: int, corner_hz: float, fs_hz: float, n: int) -> tuple[np.ndarray, int]:
    """``W`` with ``[mean; x'] = W @ [x; u_0..u_{n-1}]`` for a Butterworth low-pass at ``fs_hz``.

    ``order`` 0 (or a corner at or above Nyquist) means no filter: W averages.
    Returns (W, number of filter states).
    """
    if order <= 0 or corner_hz >= 0.5 * fs_hz:
        return np.hstack([np.zeros((1, 0)), np.full((1, n), 1.0 / n)]), 0
    A, B, C, D = signal.tf2ss(*signal.butter(order, corner_hz, fs=fs_hz))
    ns = A.shape[0]
    B, C, D = B.reshape(ns, 1), C.reshape(1, ns), float(np.asarray(D).ravel()[0])
    W = np.zeros((1 + ns, ns + n))
    Ap = [np.eye(ns)]
    for _ in range(n):
        Ap.append(A @ Ap[-1])
    # mean of y_j = C x_j + D u_j, x_j = A^j x0 + sum_{i<j} A^(j-1-i) B u_i
    W[0, :ns] = sum(C @ Ap[j] for j in range(n)).ravel() / n
    for i in range(n):
        g = D + sum((C @ Ap[j - 1 - i] @ B).item() for j in range(i + 1, n))
        W[0, ns + i] = g / n
        W[1:, ns + i] = (Ap[n - 1 - i] @ B).ravel()
    W[1:, :ns] = Ap[n]
    return W, ns


class InertialSensors:
    """Accelerometer and gyro of one profile; ``sample`` gives the HIL-rate values."""

    def __init__(self, prof: SensorProfile, rng: np.random.Generator, rate_hz: float, tr_gear: float):
        self.prof = prof
        self.rng = rng
        dt = 1.0 / rate_hz
        self.n = n = max(1, math.ceil(IMU_INTERNAL_HZ * dt - 1e-9))
        self.fs = fs = n * rate_hz
        self.frac = (np.arange(1, n + 1) / n)[:, None]                 # (n, 1) sub-sample times / dt
        self.Wa, na = block_filter_matrix(prof.accel_lpf_order, prof.accel_lpf_hz, fs, n)
        self.Wg, ng = block_filter_matrix(prof.gyro_lpf_order, prof.gyro_lpf_hz, fs, n)
        self.na, self.ng = na, ng
        self.Ba = np.zeros((na + n, 3))          # [filter state; sub-sample inputs]
        self.Bg = np.zeros((ng + n, 3))
        self.harm = np.array([1.0, 2.0, tr_gear])
        # amplitude matrices: rows (1/rev, 2/rev, tail) x axes (x, y, z); cos and sin parts
        v1, v2, vt = prof.vib_1rev_m_s2, prof.vib_2rev_m_s2, prof.vib_tail_m_s2
        acc_c = np.array([[v1, 0.0, 0.0], [0.3 * v2, 0.3 * v2, 0.0], [0.0, 0.0, 0.4 * vt]])
        acc_s = np.array([[0.0, v1, 0.0], [0.0, 0.0, v2], [0.0, vt, 0.0]])
        vg = prof.vib_gyro_rad_s
        gs = prof.gyro_g_sens_rad_s_per_m_s2
        gyr_c = np.array([[0.0, vg, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, vg]])
        gyr_s = np.array([[vg, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
        self.amp_a = np.vstack([acc_c, acc_s])          # (6, 3) against [cos h psi; sin h psi]
        self.amp_g = np.vstack([gyr_c, gyr_s])
        self.vib = bool(np.any(self.amp_a) or np.any(self.amp_g))
        self.g_sens = gs
        # the white floor per sub-sample, from the noise density
        root = math.sqrt(0.5 * fs)
        self.sig = np.array([prof.accel_nd_m_s2_rthz * root] * 3 + [prof.gyro_nd_rad_s_rthz * root] * 3)
        self.white = bool(np.any(self.sig))
        self._z = np.zeros((0, 6))
        self._zi = 0
        sgn = rng.standard_normal(6)
        self.accel_bias = tuple(float(x) * prof.accel_bias_m_s2 for x in sgn[:3])
        self.gyro_bias = [float(x) * prof.gyro_bias_rad_s for x in sgn[3:]]
        self.rw_kick = prof.gyro_bias_rw_rad_s_rts * math.sqrt(dt)
        self._rw = np.zeros((0, 3))
        self._rwi = 0
        self.prev = None                           # truth (f_b, w_b) at the previous sample time
        self.psi_prev = 0.0

    def _noise(self) -> np.ndarray:
        n = self.n
        if self._zi + n > len(self._z):
            self._z = self.rng.standard_normal((_ROWS * n, 6)) * self.sig
            self._zi = 0
        z = self._z[self._zi:self._zi + n]
        self._zi += n
        return z

    def sample(self, f_b, w_b, psi: float, om_ratio: float):
        """(accel m/s^2, gyro rad/s) at the HIL rate; ``psi`` the rotor azimuth at the sample time."""
        cur = np.array((*f_b, *w_b))
        prev = self.prev if self.prev is not None else cur
        self.prev = cur
        u = prev + (cur - prev) * self.frac                                 # (n, 6) truth
        if self.white:
            u = u + self._noise()
        if self.vib and om_ratio > 0.0:
            dpsi = psi - self.psi_prev
            if dpsi < 0.0:
                dpsi += 4.0 * math.pi                                       # psi is kept modulo 4 pi
            ang = (self.psi_prev + dpsi * self.frac) * self.harm            # (n, 3)
            cs = np.hstack([np.cos(ang), np.sin(ang)])                      # (n, 6)
            s2 = om_ratio * om_ratio
            u[:, :3] += (cs @ self.amp_a) * s2
            u[:, 3:] += (cs @ self.amp_g) * s2
        self.psi_prev = psi
        if self.g_sens:
            u[:, 3:] += self.g_sens * u[:, :3]          # g-sensitivity: gravity, manoeuvre and vibration
        Ba, Bg, na, ng = self.Ba, self.Bg, self.na, self.ng
        Ba[na:] = u[:, :3]
        Bg[ng:] = u[:, 3:]
        oa = self.Wa @ Ba
        og = self.Wg @ Bg
        Ba[:na] = oa[1:]
        Bg[:ng] = og[1:]
        gb = self.gyro_bias
        if self.rw_kick:
            if self._rwi >= len(self._rw):
                self._rw = (self.rng.standard_normal((_ROWS, 3)) * self.rw_kick).tolist()
                self._rwi = 0
            z = self._rw[self._rwi]
            self._rwi += 1
            gb[0] += z[0]
            gb[1] += z[1]
            gb[2] += z[2]
        a, g = oa[0].tolist(), og[0].tolist()
        ab = self.accel_bias
        return ((a[0] + ab[0], a[1] + ab[1], a[2] + ab[2]), (g[0] + gb[0], g[1] + gb[1], g[2] + gb[2]))


def alias_hz(f_hz: float, fs_hz: float) -> float:
    """Where a line at ``f_hz`` appears when sampled at ``fs_hz`` (folded into 0..fs/2)."""
    r = f_hz % fs_hz
    return min(r, fs_hz - r)


def line_gain(prof: SensorProfile, which: str, f_hz: float, rate_hz: float) -> float:
    """Amplitude gain of the anti-alias filter and the block average for a line at ``f_hz`` (before sampling).

    ``which`` is "accel" or "gyro"; the gain is what the HIL sample keeps of a
    vibration line, which then appears at ``alias_hz(f_hz, rate_hz)``.
    """
    n = max(1, math.ceil(IMU_INTERNAL_HZ / rate_hz - 1e-9))
    fs = n * rate_hz
    order, corner = ((prof.accel_lpf_order, prof.accel_lpf_hz) if which == "accel"
                     else (prof.gyro_lpf_order, prof.gyro_lpf_hz))
    w = 2.0 * math.pi * f_hz / fs
    h = 1.0
    if order > 0 and corner < 0.5 * fs:
        b, a = signal.butter(order, corner, fs=fs)
        h = abs(signal.freqz(b, a, worN=[w])[1][0])
    avg = abs(np.exp(-1j * w * np.arange(n)).sum()) / n
    return float(h * avg)
