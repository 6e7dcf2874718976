"""The inertial sensors as hardware: sampled at >= 1 kHz through an anti-alias low-pass, averaged to the HIL rate.

Inside one HIL period of length dt the sensor takes ``N = ceil(1000 Hz * dt)``
samples (1080 Hz at 120 Hz, 1000 Hz at 200 Hz).  Each sub-sample is the truth
(linearly interpolated between the previous and the current sample time) plus
rotor-locked vibration plus a white floor (the noise density times
sqrt(f_internal / 2)); it passes the anti-alias low-pass (Butterworth, order
and corner per profile: the RC poles of a 2008 analogue ADXL330 / ADXRS300 at
50 Hz, a current MEMS's digital low-pass), and the HIL value is the mean of
the filtered sub-samples, as a delta-v / delta-angle IMU reports it.

The filter and the average are linear, so for a block of N inputs ``U`` and the
filter state ``x`` one matrix gives both the block mean and the next state::

    [mean; x'] = W @ [x; U]          (W is (1 + n) x (n + N), built once)

which makes the whole 1 kHz chain one small compiled kernel (:func:`_block`, numba) per HIL sample.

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
from numba import njit

from plant.params import SensorProfile

IMU_INTERNAL_HZ = 1000.0
_ROWS = 4096          # sub-sample noise rows drawn at a time


def butter_lowpass(order: int, corner_hz: float, fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Digital Butterworth low-pass (bilinear transform, prewarped), orders 1 and 2: ``(b, a)``.

    The same coefficients as ``scipy.signal.butter(order, corner_hz, fs=fs_hz)``
    (a test checks), without importing scipy.signal in the plant process.
    """
    k = math.tan(math.pi * corner_hz / fs_hz)
    if order == 1:
        return np.array([k, k]) / (1.0 + k), np.array([1.0, (k - 1.0) / (k + 1.0)])
    if order == 2:
        r2 = math.sqrt(2.0)
        nrm = 1.0 / (1.0 + r2 * k + k * k)
        b0 = k * k * nrm
        return (np.array([b0, 2.0 * b0, b0]),
                np.array([1.0, 2.0 * (k * k - 1.0) * nrm, (1.0 - r2 * k + k * k) * nrm]))
    raise ValueError(f"anti-alias filter order {order}: 1 or 2")


def _tf2ss(b: np.ndarray, a: np.ndarray):
    """Controllable canonical state space of ``b(z)/a(z)`` (a[0] = 1, len(b) = len(a))."""
    n = len(a) - 1
    A = np.zeros((n, n))
    A[0, :] = -a[1:]
    A[1:, :-1] = np.eye(n - 1)
    B = np.zeros(n)
    B[0] = 1.0
    C = b[1:] - a[1:] * b[0]
    return A, B, C, float(b[0])


def block_filter_matrix(order: int, corner_hz: float, fs_hz: float, n: int) -> tuple[np.ndarray, int]:
    """``W`` with ``[mean; x'] = W @ [x; u_0..u_{n-1}]`` for a Butterworth low-pass at ``fs_hz``.

    ``order`` 0 (or a corner at or above Nyquist) means no filter: W averages.
    Returns (W, number of filter states).
    """
    if order <= 0 or corner_hz >= 0.5 * fs_hz:
        return np.hstack([np.zeros((1, 0)), np.full((1, n), 1.0 / n)]), 0
    A, B, C, D = _tf2ss(*butter_lowpass(order, corner_hz, fs_hz))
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


_GRID = 16384           # points of the line-response table over one period of K (2 pi N rad)


class InertialSensors:
    """Accelerometer and gyro of one profile; ``sample`` gives the HIL-rate values.

    Both sit behind the same anti-alias low-pass; g-sensitivity is folded in once
    (the gyro columns of the truth, of the vibration amplitudes and of the
    sub-sample noise carry ``g_sens`` times the accelerometer's).

    The block matrix ``W`` is applied in closed form, in floats: for the truth
    (interpolated linearly, so only ``W 1`` and ``W frac`` matter), for the white
    noise (the sub-sample noise is drawn in blocks and pushed through ``W`` with
    one numpy product per block), and for each vibration line, whose sub-samples
    are ``exp(i h (psi0 + delta f_j))``: ``W`` applied to them is
    ``exp(i h psi0) K(h delta)`` with ``K(theta) = sum_j W_j exp(i theta f_j)``
    tabulated once (the rotor speed is taken as constant within one HIL period).
    """

    def __init__(self, prof: SensorProfile, rng: np.random.Generator, rate_hz: float, tr_gear: float):
        self.prof = prof
        self.rng = rng
        dt = 1.0 / rate_hz
        self.n = n = max(1, math.ceil(IMU_INTERNAL_HZ * dt - 1e-9))
        self.fs = fs = n * rate_hz
        frac = np.arange(1, n + 1) / n                               # sub-sample times / dt
        W, ns = block_filter_matrix(prof.imu_lpf_order, prof.imu_lpf_hz, fs, n)
        self.W, self.ns = W, ns
        Wx, Wu = W[:, :ns], W[:, ns:]
        self.rows = rows = 1 + ns
        g1, gf = Wu.sum(axis=1), Wu @ frac
        self.M1 = np.hstack([Wx, (g1 - gf)[:, None], gf[:, None]])     # @ [state; previous; current]
        period = 2.0 * math.pi * n                                  # K(theta) repeats (f_j = (j + 1) / n)
        theta = np.linspace(0.0, period, _GRID + 1)
        K = Wu @ np.exp(1j * np.outer(frac, theta))                 # (rows, grid + 1)
        self.inv_dth = _GRID / period
        self.harm = (1.0, 2.0, float(tr_gear))
        gs = self.g_sens = prof.gyro_g_sens_rad_s_per_m_s2
        # amplitudes: rows [cos h1, cos h2, cos tail, sin h1, sin h2, sin tail], columns ax ay az gx gy gz
        v1, v2, vt, vg = prof.vib_1rev_m_s2, prof.vib_2rev_m_s2, prof.vib_tail_m_s2, prof.vib_gyro_rad_s
        acc = np.array([[v1, 0.0, 0.0], [0.3 * v2, 0.3 * v2, 0.0], [0.0, 0.0, 0.4 * vt],
                        [0.0, v1, 0.0], [0.0, 0.0, v2], [0.0, vt, 0.0]])
        gyr = np.array([[0.0, vg, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, vg],
                        [vg, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
        amp = np.hstack([acc, gyr + gs * acc])
        self.vib = bool(np.any(amp))
        # the white floor per sub-sample, from the noise density
        root = math.sqrt(0.5 * fs)
        self.sig = np.array([prof.accel_nd_m_s2_rthz * root] * 3 + [prof.gyro_nd_rad_s_rthz * root] * 3)
        self.white = bool(np.any(self.sig))
        self._wu = Wu
        self._nz = np.zeros((0, rows, 6))      # a block of sub-sample noise through W, one (rows, 6) per sample
        self._nzi = 0
        sgn = rng.standard_normal(6)
        self.accel_bias = tuple(float(x) * prof.accel_bias_m_s2 for x in sgn[:3])
        self.rw_kick = prof.gyro_bias_rw_rad_s_rts * math.sqrt(dt)
        self._rw = np.zeros((0, 3))          # a block of the gyro bias's random-walk steps
        self._rwi = 0
        self._amp = amp
        self._K = K
        # the kernel's state, one array: rows 0..ns-1 the filter state (6 channels each), row ns the
        # previous sample's truth (g-sensitivity folded), row ns + 1 the biases (accel x y z, gyro x y z)
        self.state = np.zeros((ns + 2, 6))
        self.state[ns + 1, :3] = self.accel_bias
        self.state[ns + 1, 3:] = [float(x) * prof.gyro_bias_rad_s for x in sgn[3:]]
        self._first = True                   # no previous sample yet: the first one stands in for it
        self.psi_prev = 0.0

    @property
    def gyro_bias(self) -> tuple:
        """The gyro bias now (it walks), rad/s."""
        return tuple(self.state[self.ns + 1, 3:].tolist())

    def _noise(self) -> int:
        """Index of the next sample's sub-sample noise through W in the block ``_nz`` (drawn ``_ROWS`` at a time)."""
        i = self._nzi
        if i >= len(self._nz):
            z = self.rng.standard_normal((_ROWS, self.n, 6))
            z *= self.sig
            z[:, :, 3:] += self.g_sens * z[:, :, :3]
            self._nz = np.matmul(self._wu, z)       # (rows, n) @ (n, 6) per sample
            i = 0
        self._nzi = i + 1
        return i

    def _walk(self) -> int:
        """Index of the gyro bias's next random-walk step in the block ``_rw`` (drawn ``_ROWS`` at a time)."""
        i = self._rwi
        if i >= len(self._rw):
            self._rw = self.rng.standard_normal((_ROWS, 3)) * self.rw_kick
            i = 0
        self._rwi = i + 1
        return i

    def sample(self, f_b, w_b, psi: float, om_ratio: float):
        """(accel m/s^2, gyro rad/s) at the HIL rate; ``psi`` the rotor azimuth at the sample time."""
        i_nz, i_rw, dpsi, p0, first = self.advance(psi)
        return _block(self.state, first, f_b, w_b, self.g_sens, self._nz, i_nz, self._rw, i_rw,
                      self.vib and om_ratio > 0.0, dpsi, p0, om_ratio * om_ratio, self.M1, self._amp, self.harm,
                      self._K, self.inv_dth)

    def advance(self, psi: float) -> tuple:
        """The next sample's ``(i_nz, i_rw, dpsi, p0, first)`` for :func:`_block` (noise rows drawn as needed,
        sub-sample noise first, then the bias walk); ``psi`` the rotor azimuth at the sample time."""
        i_nz = self._noise() if self.white else -1
        i_rw = self._walk() if self.rw_kick else -1
        p0 = self.psi_prev
        dpsi = psi - p0
        if dpsi < 0.0:
            dpsi += 4.0 * math.pi                                           # psi is kept modulo 4 pi
        self.psi_prev = psi
        first, self._first = self._first, False
        return i_nz, i_rw, dpsi, p0, first


@njit(cache=True)
def _block(state, first, f_b, w_b, gs, nz, i_nz, rw, i_rw, vib, dpsi, p0, s2, M, amp, harm, K, inv_dth):
    """One HIL sample: ``(accel, gyro)`` from the true specific force ``f_b`` and rate ``w_b``.

    The block filter ``[mean; x'] = M1 @ [x; previous; current] + Re P @ A_cos + Im P @ A_sin
    + noise`` of :class:`InertialSensors`, per channel in floats, on the truth with the gyro's
    g-sensitivity ``gs`` folded in; then the biases (the gyro's walks by ``rw[i_rw]``).
    ``state`` is :attr:`InertialSensors.state` (filter, previous truth, biases), updated in
    place; ``first``: no previous sample (the current one stands in).  ``M`` is M1, ``amp``
    the line amplitudes (rows cos 1/rev, 2/rev, tail, then sin), each line's response ``P``
    interpolated in the table ``K`` at ``h dpsi`` and turned to the line's phase ``h psi0``
    (scaled by ``s2`` = (Omega/Omega_nom)^2); ``nz[i_nz]`` the sample's noise through W
    (``i_nz`` < 0: none).  ``vib`` False: the rotor is stopped, no lines.  Zero amplitudes
    are left out of the sums, which run in a fixed order (numba, no fastmath): the same run
    gives the same bits.
    """
    rows, ns = M.shape[0], state.shape[0] - 2
    x = state[:ns]
    prev = state[ns]
    bias = state[ns + 1]
    fx, fy, fz = f_b
    cur = (fx, fy, fz, w_b[0] + gs * fx, w_b[1] + gs * fy, w_b[2] + gs * fz)
    if first:
        for c in range(6):
            prev[c] = cur[c]
    lines = np.empty((rows, 6))          # each line's response, Re then Im, per row
    out = np.empty((rows, 6))
    if vib:
        for hi in range(3):
            hh = harm[hi]
            th = (hh * dpsi * inv_dth) % _GRID
            i = int(th)
            t = th - i
            e = complex(math.cos(hh * p0) * s2, math.sin(hh * p0) * s2)
            for r in range(rows):
                a = K[r, i]
                z = (a + t * (K[r, i + 1] - a)) * e
                lines[r, hi] = z.real
                lines[r, 3 + hi] = z.imag
    for r in range(rows):
        for c in range(6):
            o = M[r, ns] * prev[c] if ns == 0 else M[r, 0] * x[0, c]
            for j in range(1, ns):
                o += M[r, j] * x[j, c]
            if ns:
                o += M[r, ns] * prev[c]
            o += M[r, ns + 1] * cur[c]
            if vib:
                for k in range(6):
                    if amp[k, c] != 0.0:
                        o += lines[r, k] * amp[k, c]
            if i_nz >= 0:
                o += nz[i_nz, r, c]
            out[r, c] = o
    for j in range(ns):
        for c in range(6):
            x[j, c] = out[1 + j, c]
    for c in range(6):
        prev[c] = cur[c]
    if i_rw >= 0:
        for c in range(3):
            bias[3 + c] += rw[i_rw, c]
    return ((out[0, 0] + bias[0], out[0, 1] + bias[1], out[0, 2] + bias[2]),
            (out[0, 3] + bias[3], out[0, 4] + bias[4], out[0, 5] + bias[5]))


def alias_hz(f_hz: float, fs_hz: float) -> float:
    """Where a line at ``f_hz`` appears when sampled at ``fs_hz`` (folded into 0..fs/2)."""
    r = f_hz % fs_hz
    return min(r, fs_hz - r)


def line_gain(prof: SensorProfile, f_hz: float, rate_hz: float) -> float:
    """Amplitude gain of the anti-alias filter and the block average for a line at ``f_hz`` (before sampling).

    The gain is what the HIL sample keeps of a vibration line, which then
    appears at ``alias_hz(f_hz, rate_hz)``.
    """
    n = max(1, math.ceil(IMU_INTERNAL_HZ / rate_hz - 1e-9))
    fs = n * rate_hz
    order, corner = prof.imu_lpf_order, prof.imu_lpf_hz
    w = 2.0 * math.pi * f_hz / fs
    h = 1.0
    if order > 0 and corner < 0.5 * fs:
        b, a = butter_lowpass(order, corner, fs)
        zk = np.exp(-1j * w * np.arange(len(a)))
        h = abs((b @ zk) / (a @ zk))
    avg = abs(np.exp(-1j * w * np.arange(n)).sum()) / n
    return float(h * avg)
