"""Sensor models (pure; noise pre-generated in blocks from injected numpy Generators).

Every model turns the true state at a sample time into what the autopilot's
hardware would report (interfaces.md 3 units); docs/plant.md gives each number's source:

* accelerometer and gyro: plant.imu (sampled at >= 1 kHz through the anti-alias
  low-pass, averaged to the HIL rate; rotor-locked vibration, bias, bias random
  walk, g-sensitivity);
* magnetometer (gauss): (I + S) T_IB B_NED (WMM at home, soft iron S) + hard iron +
  the motor current's field (proportional to the load) + white noise (fraction of |B|);
* barometer: ISA pressure at the true altitude, a slow Gauss-Markov drift and noise
  (expressed in metres), the rotor's downwash on the static port (steady and
  gusty, ~ 1/2 rho v_i^2), the port's dynamic-pressure error (~ 1/2 rho V_air^2)
  and the overpressure under the disc in ground effect;
* airspeed: differential pressure 1/2 rho u_a |u_a| along the body x axis (hPa);
* temperature: ISA at altitude + noise;
* GPS (see :class:`Gps`): Gauss-Markov position error with minutes of correlation,
  occasional jumps, white velocity noise, latency, time to first fix, satellites.
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np
from numba import njit

from link.hil import GpsSample
from plant.dynamics import OUT_N
from plant.imu import InertialSensors, _block
from plant.params import G_M_S2, SensorProfile

BLOCK = 2048
ALL_FIELDS = 0x1FFF
_WASH_TAU_S = 0.2


class NoiseBlock:
    """Standard normal rows of width ``k``, drawn ``BLOCK`` rows at a time, read by the kernels by index.

    A block is one flat array (one object for the garbage collector, not one per
    row: a block of row lists made the collector's full pass over the
    interpreter's ~80 000 objects come every few thousand samples).
    """

    def __init__(self, rng: np.random.Generator, k: int):
        self.rng, self.k = rng, k
        self.arr = np.zeros(0)         # the block, rows one after the other
        self.i = 0

    def ready(self) -> int:
        """The index in ``arr`` where the next row starts (a new block drawn when this one is used up), not yet
        taken: the caller adds ``k`` to ``i`` if it takes it."""
        if self.i >= len(self.arr):
            self.arr = self.rng.standard_normal((BLOCK, self.k)).ravel()
            self.i = 0
        return self.i

    def row(self) -> int:
        """:meth:`ready`, taken."""
        i = self.ready()
        self.i = i + self.k
        return i


# the constants of the model's part of :func:`_sense` (plant.model builds the array in this order)
SENSE_CONSTANTS = ("dt g mr_h zh_min zh_max mr_r ge_exp bus_v om_nom home_alt isa_t0 isa_lapse isa_p0 isa_exp "
                   "r_air isa_t0_lapse inv_isa_exp").split()


class Imu:
    """Accelerometer, gyro, magnetometer, barometer, airspeed and thermometer."""

    def __init__(self, prof: SensorProfile, rng: np.random.Generator, rate_hz: float,
                 mag_ned_gauss, tr_gear: float):
        self.prof = prof
        self.noise = NoiseBlock(rng, 7)
        self.inertial = InertialSensors(prof, rng, rate_hz, tr_gear) if prof.hardware else None
        self.accel_bias = self.inertial.accel_bias if self.inertial else (0.0, 0.0, 0.0)
        self.mag_ned = tuple(float(x) for x in mag_ned_gauss)
        mag_sigma = prof.mag_noise_frac * math.sqrt(sum(x * x for x in self.mag_ned))
        xx, yy, zz, xy, xz, yz = prof.mag_soft_iron
        soft = (1.0 + xx, xy, xz, xy, 1.0 + yy, yz, xz, yz, 1.0 + zz)
        dt = 1.0 / rate_hz
        drift_phi = math.exp(-dt / prof.baro_drift_tau_s)
        wash_phi = math.exp(-dt / _WASH_TAU_S)
        # the constants :func:`_sense` reads, in its order
        self.c = np.array([*self.mag_ned, *soft, *prof.mag_hard_iron_gauss, *prof.mag_motor_gauss_per_a, mag_sigma,
                           drift_phi, prof.baro_drift_m * math.sqrt(1.0 - drift_phi ** 2),
                           wash_phi, prof.baro_wash_gust * math.sqrt(1.0 - wash_phi ** 2),
                           prof.baro_noise_m, prof.baro_wash_k, prof.baro_dyn_k, prof.baro_ground_k,
                           prof.diff_noise_hpa, prof.temp_noise_c, G_M_S2], dtype=float)
        self.baro = np.zeros(2)          # the baro's drift (m) and the wash's fluctuation, Gauss-Markov
        # without the inertial hardware, stand-ins for the kernel's IMU arguments (typed as the real ones)
        self._ins = (np.zeros((2, 6)), 0.0, np.zeros((0, 1, 6)), np.zeros((0, 3)), np.zeros((1, 2)),
                     np.zeros((6, 6)), (1.0, 2.0, 1.0), np.zeros((1, 2), dtype=complex), 0.0)
        # load the kernel from numba's cache (or compile it) now, on scratch data, not in the first step
        st, gs, nz, rw, M, amp, harm, K, inv_dth = self._ins
        o = np.zeros(OUT_N)
        o[2] = 1.0
        _sense(o, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, np.ones(len(SENSE_CONSTANTS)), self.c.copy(), np.zeros(7),
               0, np.zeros(2), False, st.copy(), False, gs, nz, -1, rw, -1, False, 0.0, 0.0, M, amp, harm, K, inv_dth)

    @property
    def gyro_bias(self) -> tuple:
        """The gyro bias now (it walks), rad/s."""
        return self.inertial.gyro_bias if self.inertial else (0.0, 0.0, 0.0)

    def sense(self, o, v0, wind, q_eng: float, psi: float, cm):
        """One sample's sensor values from the model's kernel output ``o`` (state and rotation, plant.dynamics
        ``OUT_*``): :func:`_sense` (its docstring gives the return).  ``v0`` the velocity at the period's start,
        ``wind`` the air's velocity (NED), ``q_eng`` the motor torque, ``psi`` the rotor azimuth (rad) now,
        ``cm`` the model's constants (``SENSE_CONSTANTS``)."""
        iz = self.noise.row()
        ins = self.inertial
        if ins is None:
            st, gs, nz, rw, M, amp, harm, K, inv_dth = self._ins
            return _sense(o, v0, wind, q_eng, cm, self.c, self.noise.arr, iz, self.baro, False, st, False, gs,
                          nz, -1, rw, -1, False, 0.0, 0.0, M, amp, harm, K, inv_dth)
        i_nz, i_rw, dpsi, p0, first = ins.advance(psi)
        return _sense(o, v0, wind, q_eng, cm, self.c, self.noise.arr, iz, self.baro, True, ins.state, first,
                      ins.g_sens, ins._nz, i_nz, ins._rw, i_rw, ins.vib, dpsi, p0, ins.M1, ins._amp, ins.harm,
                      ins._K, ins.inv_dth)


@njit(cache=True)
def _sense(o, v0, wind, q_eng, cm, c, zs, iz, baro, hw, st, first, gs, nz, i_nz, rw, i_rw, vib, dpsi, p0, M, amp,
           harm, K, inv_dth):
    """What the sensors see at the end of a period, and what they report (the module docstring's models).

    From the state and rotation in ``o`` (plant.dynamics ``OUT_*``): the specific force (the period's mean
    dv/dt minus gravity, body axes), the air data (ISA at the altitude; the rotor's inflow, the air speed,
    the ground effect (R/4z)^2 and the motor current for the baro and magnetometer); then the IMU
    (plant.imu ``_block`` with ``st .. inv_dth``, ``hw`` False: the truth), magnetometer, barometer,
    airspeed and thermometer with the noise row ``zs[iz:iz + 7]``; ``baro`` (drift, wash) updated in place.
    Returns ``(accel, gyro, mag, abs_pressure_hpa, diff_pressure_hpa, pressure_alt_m, temperature_c,
    specific force, (T K, p Pa, rho))``.  IEEE arithmetic in the written order (numba, no fastmath).
    """
    (dt, g, mr_h, zh_min, zh_max, mr_r, ge_exp, bus_v, om_nom, home_alt, isa_t0, isa_lapse, isa_p0, isa_exp,
     r_air, isa_t0_lapse, inv_isa_exp) = cm
    d, vn, ve, vd, p, q, r, vi, om1 = o[2], o[3], o[4], o[5], o[10], o[11], o[12], o[15], o[16]
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = o[19], o[20], o[21], o[22], o[23], o[24], o[25], o[26], o[27]
    wn, we, wd = wind
    fn = (vn - v0[0]) / dt
    fe = (ve - v0[1]) / dt
    fd = (vd - v0[2]) / dt - g
    f_b = (r0 * fn + r3 * fe + r6 * fd, r1 * fn + r4 * fe + r7 * fd, r2 * fn + r5 * fe + r8 * fd)
    w_b = (p, q, r)
    an, ae, ad = vn - wn, ve - we, vd - wd
    u_air = r0 * an + r3 * ae + r6 * ad
    v_air = r1 * an + r4 * ae + r7 * ad
    zh = mr_h * r8 - d
    zh = zh if zh > zh_min else zh_min
    ge = (mr_r / (4.0 * zh)) ** ge_exp if zh < zh_max else 0.0     # a run-time 2.0: libm's pow, as CPython's
    vair2 = u_air * u_air + v_air * v_air
    amps = q_eng * om1 / bus_v
    # ISA at the altitude (plant.dynamics.isa)
    t_k = isa_t0 - isa_lapse * (home_alt - d)
    p_pa = isa_p0 * (t_k / isa_t0) ** isa_exp
    rho = p_pa / (r_air * t_k)
    if hw:
        om_ratio = om1 / om_nom
        acc, gyr = _block(st, first, f_b, w_b, gs, nz, i_nz, rw, i_rw, vib and om_ratio > 0.0, dpsi, p0,
                          om_ratio * om_ratio, M, amp, harm, K, inv_dth)
    else:
        acc, gyr = f_b, w_b
    (mn, me, md, s0, s1, s2, s3, s4, s5, s6, s7, s8, hi0, hi1, hi2, mo0, mo1, mo2, ms, drift_phi, drift_kick,
     wash_phi, wash_kick, baro_noise_m, baro_wash_k, baro_dyn_k, baro_ground_k, diff_noise, temp_noise, g0) = c
    bx = r0 * mn + r3 * me + r6 * md
    by = r1 * mn + r4 * me + r7 * md
    bz = r2 * mn + r5 * me + r8 * md
    mx = s0 * bx + s1 * by + s2 * bz + hi0 + mo0 * amps + ms * zs[iz]
    my = s3 * bx + s4 * by + s5 * bz + hi1 + mo1 * amps + ms * zs[iz + 1]
    mz = s6 * bx + s7 * by + s8 * bz + hi2 + mo2 * amps + ms * zs[iz + 2]
    # barometer: drift and noise in metres (through dp/dh = -rho g), pressure errors in Pa
    drift = baro[0] * drift_phi + drift_kick * zs[iz + 5]
    wash = baro[1] * wash_phi + wash_kick * zs[iz + 6]
    baro[0] = drift
    baro[1] = wash
    err_m = drift + baro_noise_m * zs[iz + 3]
    qi = 0.5 * rho * vi * vi
    dp = (-baro_wash_k * qi * (1.0 + wash) - baro_dyn_k * 0.5 * rho * vair2
          + baro_ground_k * 4.0 * qi * ge)            # T/A = 2 rho v_i^2 = 4 q_i
    p_meas = p_pa - rho * g0 * err_m + dp
    diff_pa = 0.5 * rho * u_air * abs(u_air)
    return (acc, gyr, (mx, my, mz), p_meas * 0.01, diff_pa * 0.01 + diff_noise * zs[iz + 4],
            isa_t0_lapse * (1.0 - (p_meas / isa_p0) ** inv_isa_exp),       # plant.dynamics.isa_altitude
            t_k - 273.15 + temp_noise * zs[iz + 4], f_b, (t_k, p_pa, rho))


def _norm_ppf(p: float) -> float:
    """Standard normal quantile (a draw below it has probability ``p``)."""
    from statistics import NormalDist
    return NormalDist().inv_cdf(p)


class Gps:
    """A 4-5 Hz receiver: Gauss-Markov position error per axis with jumps, latency, first fix."""

    def __init__(self, prof: SensorProfile, rng: np.random.Generator, rate_hz: float, gps_rate_hz: float):
        self.prof, self.rng = prof, rng
        self.dt = 1.0 / gps_rate_hz
        self.phi = math.exp(-self.dt / prof.gps_pos_tau_s)
        p_jump = self.dt / prof.gps_jump_interval_s if prof.gps_jump_interval_s > 0 else 0.0
        self.jump_below = _norm_ppf(p_jump) if p_jump else -math.inf      # a jump when z < this
        self.err = [0.0, 0.0, 0.0]
        self.delay_samples = int(round(prof.gps_latency_s * rate_hz))
        self.history: deque = deque(maxlen=self.delay_samples + 1)
        self.k_prev = 0

    def record(self, pos_ned, vel_ned):
        self.history.append((pos_ned, vel_ned))

    def due(self, k: int, rate_hz: float, gps_rate_hz: float) -> bool:
        kk = int(k * gps_rate_hz // rate_hz)
        if kk != self.k_prev:
            self.k_prev = kk
            return True
        return False

    def sample(self, t_us: int, to_geodetic):
        pr = self.prof
        z = self.rng.standard_normal(9)
        kick = math.sqrt(1.0 - self.phi ** 2)
        sig = (pr.gps_pos_sigma_m, pr.gps_pos_sigma_m, pr.gps_alt_sigma_m)
        jump = float(z[6]) < self.jump_below
        for i in range(3):
            self.err[i] = self.err[i] * self.phi + sig[i] * kick * float(z[i])
            if jump:                 # a satellite enters or leaves the solution
                self.err[i] += pr.gps_jump_m * float(z[7 + (i % 2)]) * (2.0 if i == 2 else 1.0)
        (n, e, d), (vn, ve, vd) = self.history[0]
        fix = t_us >= pr.gps_ttff_s * 1e6
        if not fix:
            return GpsSample(t_us=t_us, fix_type=1, lat_deg=0.0, lon_deg=0.0, alt_m=0.0,
                             eph_m=99.99, epv_m=99.99, vel_n_m_s=(0.0, 0.0, 0.0), satellites=3)
        lat, lon, alt = to_geodetic(n + self.err[0], e + self.err[1], d + self.err[2])
        sv = pr.gps_vel_noise_m_s
        return GpsSample(
            t_us=t_us, fix_type=3, lat_deg=lat, lon_deg=lon, alt_m=alt,
            eph_m=max(0.5, 1.5 * pr.gps_pos_sigma_m), epv_m=max(0.8, 1.5 * pr.gps_alt_sigma_m),
            vel_n_m_s=(vn + sv * float(z[3]), ve + sv * float(z[4]), vd + sv * float(z[5])),
            satellites=pr.gps_satellites)
