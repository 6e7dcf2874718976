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

from link.hil import GpsSample
from plant.imu import InertialSensors
from plant.params import G_M_S2, SensorProfile

BLOCK = 2048
ALL_FIELDS = 0x1FFF
_WASH_TAU_S = 0.2


class NoiseBlock:
    """Standard normal rows of width ``k``, drawn ``BLOCK`` rows at a time, as Python lists.

    A block is kept as one flat list (one object for the garbage collector, not
    one per row: a block of row lists made the collector's full pass over the
    interpreter's ~80 000 objects come every few thousand samples).
    """

    def __init__(self, rng: np.random.Generator, k: int):
        self.rng, self.k = rng, k
        self.flat: list = []
        self.i = 0

    def next(self) -> list:
        i, k = self.i, self.k
        if i >= len(self.flat):
            self.flat = self.rng.standard_normal((BLOCK, k)).ravel().tolist()
            i = 0
        self.i = i + k
        return self.flat[i:i + k]


class Imu:
    """Accelerometer, gyro, magnetometer, barometer, airspeed and thermometer."""

    def __init__(self, prof: SensorProfile, rng: np.random.Generator, rate_hz: float,
                 mag_ned_gauss, tr_gear: float):
        self.prof = prof
        self.noise = NoiseBlock(rng, 7)
        self.inertial = InertialSensors(prof, rng, rate_hz, tr_gear) if prof.hardware else None
        self.accel_bias = self.inertial.accel_bias if self.inertial else (0.0, 0.0, 0.0)
        self.mag_ned = tuple(float(x) for x in mag_ned_gauss)
        self.mag_sigma = prof.mag_noise_frac * math.sqrt(sum(x * x for x in self.mag_ned))
        self.hard_iron = tuple(prof.mag_hard_iron_gauss)
        xx, yy, zz, xy, xz, yz = prof.mag_soft_iron
        self.soft = (1.0 + xx, xy, xz, xy, 1.0 + yy, yz, xz, yz, 1.0 + zz)
        self.motor = tuple(prof.mag_motor_gauss_per_a)
        dt = 1.0 / rate_hz
        self.drift_phi = math.exp(-dt / prof.baro_drift_tau_s)
        self.drift_kick = prof.baro_drift_m * math.sqrt(1.0 - self.drift_phi ** 2)
        self.baro_drift_m = 0.0
        self.wash_phi = math.exp(-dt / _WASH_TAU_S)
        self.wash_kick = prof.baro_wash_gust * math.sqrt(1.0 - self.wash_phi ** 2)
        self.wash = 0.0

    @property
    def gyro_bias(self) -> tuple:
        """The gyro bias now (it walks), rad/s."""
        return self.inertial.gyro_bias if self.inertial else (0.0, 0.0, 0.0)

    def sample(self, t_us, f_b, w_b, R, psi, om_ratio, p_pa, t_k, rho, u_air, air):
        """One HIL_SENSOR's values.

        ``R`` is the body->NED 9-tuple, ``psi`` the rotor azimuth (rad); ``air`` is
        ``(v_i, V_air^2, (R/4z)^2, motor current A)`` for the baro and magnetometer.
        """
        pr = self.prof
        z = self.noise.next()
        if self.inertial is not None:
            acc, gyr = self.inertial.sample(f_b, w_b, psi, om_ratio)
        else:
            acc, gyr = tuple(f_b), tuple(w_b)
        vi, vair2, ge, amps = air
        mn, me, md = self.mag_ned
        bx = R[0] * mn + R[3] * me + R[6] * md
        by = R[1] * mn + R[4] * me + R[7] * md
        bz = R[2] * mn + R[5] * me + R[8] * md
        S = self.soft
        ms = self.mag_sigma
        hi, mo = self.hard_iron, self.motor
        mx = S[0] * bx + S[1] * by + S[2] * bz + hi[0] + mo[0] * amps + ms * z[0]
        my = S[3] * bx + S[4] * by + S[5] * bz + hi[1] + mo[1] * amps + ms * z[1]
        mz = S[6] * bx + S[7] * by + S[8] * bz + hi[2] + mo[2] * amps + ms * z[2]
        # barometer: drift and noise in metres (through dp/dh = -rho g), pressure errors in Pa
        self.baro_drift_m = self.baro_drift_m * self.drift_phi + self.drift_kick * z[5]
        self.wash = self.wash * self.wash_phi + self.wash_kick * z[6]
        err_m = self.baro_drift_m + pr.baro_noise_m * z[3]
        qi = 0.5 * rho * vi * vi
        dp = (-pr.baro_wash_k * qi * (1.0 + self.wash) - pr.baro_dyn_k * 0.5 * rho * vair2
              + pr.baro_ground_k * 4.0 * qi * ge)            # T/A = 2 rho v_i^2 = 4 q_i
        p_meas = p_pa - rho * G_M_S2 * err_m + dp
        diff_pa = 0.5 * rho * u_air * abs(u_air)
        return (t_us, acc, gyr, (mx, my, mz), p_meas,
                diff_pa * 0.01 + pr.diff_noise_hpa * z[4], t_k - 273.15 + pr.temp_noise_c * z[4])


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
