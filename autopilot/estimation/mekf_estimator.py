"""EST_TYPE.MEKF as an :class:`Estimator`: the keyword gains checked and turned into
:class:`MekfParams`, and GPS velocity kept across resets and before the first sample.

The filter itself (its state, propagation, updates and monitor) is pure math in
:mod:`autopilot.estimation.mekf`, whose docstring gives the equations and the gains' meaning.
"""
from __future__ import annotations

import math

from .estimator import Estimator
from .mekf import G0, MekfParams, mekf_blank, mekf_gps, mekf_init, mekf_output, mekf_step
from .types import EST_TYPE

__all__ = ["Mekf"]


class Mekf(Estimator):
    """EST_TYPE.MEKF: gyro bias and GPS-aided acceleration compensation (autopilot.estimation.mekf)."""

    __slots__ = ("_gps_pending", "_now")
    est_type = EST_TYPE.MEKF

    def __init__(self, *, rate_hz: float, mag_ref_ned, declination_rad: float = 0.0,
                 gyro_noise_rad_s: float = math.radians(0.25), gyro_bias_rw_rad_s2: float = 1e-4,
                 accel_noise_m_s2: float = 0.30 * G0, mag_noise: float = 0.02,
                 accel_comp_noise_m_s2: float = 0.5, accel_nogps_factor: float = 1.0,
                 gps_vel_noise_m_s: float = 0.1, gps_delay_s: float = 0.2,
                 meas_period_s: float = 0.025, gps_timeout_s: float = 1.0,
                 att0_sigma_rad: float = 0.2, bias0_sigma_rad_s: float = math.radians(1.0),
                 align_s: float = 0.5, realign_s: float = 1.0, realign_n: int = 3,
                 gate_acc_rad: float = math.radians(10.0), gate_mag_rad: float = math.radians(5.0),
                 acc_gate_sigma: float = 4.0, quiet_rate_rad_s: float = 1.0, quiet_acc_m_s2: float = 2.0,
                 reset_sigma_rad: float = math.radians(3.0),
                 mag_ref_scale: float = 0.0, mag_offset_sigma: float = 0.25, mag_offset_rw: float = 1e-3,
                 max_dt_s: float | None = None):
        mx, my, mz = (float(v) for v in mag_ref_ned)
        nm = math.sqrt(mx * mx + my * my + mz * mz)
        if not (nm > 0.0 and math.isfinite(nm)):
            raise ValueError("mag_ref_ned must be a finite non-zero 3-vector")
        vals = dict(gyro_noise_rad_s=gyro_noise_rad_s, gyro_bias_rw_rad_s2=gyro_bias_rw_rad_s2,
                    accel_noise_m_s2=accel_noise_m_s2, mag_noise=mag_noise,
                    accel_comp_noise_m_s2=accel_comp_noise_m_s2, accel_nogps_factor=accel_nogps_factor,
                    gps_vel_noise_m_s=gps_vel_noise_m_s, gps_delay_s=gps_delay_s,
                    meas_period_s=meas_period_s, gps_timeout_s=gps_timeout_s,
                    att0_sigma_rad=att0_sigma_rad, bias0_sigma_rad_s=bias0_sigma_rad_s, align_s=align_s,
                    realign_s=realign_s, realign_n=realign_n, gate_acc_rad=gate_acc_rad,
                    gate_mag_rad=gate_mag_rad, acc_gate_sigma=acc_gate_sigma,
                    quiet_rate_rad_s=quiet_rate_rad_s, quiet_acc_m_s2=quiet_acc_m_s2,
                    reset_sigma_rad=reset_sigma_rad, mag_ref_scale=mag_ref_scale,
                    mag_offset_sigma=mag_offset_sigma, mag_offset_rw=mag_offset_rw)
        for k, v in vals.items():
            if not (v >= 0.0 and math.isfinite(v)):
                raise ValueError(f"{k} must be finite and >= 0, got {v}")
        if accel_noise_m_s2 <= 0.0 or mag_noise <= 0.0:
            raise ValueError("accel_noise_m_s2 and mag_noise must be positive")
        if gps_delay_s > 2.0:
            raise ValueError(f"gps_delay_s must be <= 2 s, got {gps_delay_s}")
        params = MekfParams((mx / nm, my / nm, mz / nm), gyro_noise_rad_s / math.sqrt(rate_hz),
                            gyro_bias_rw_rad_s2, accel_noise_m_s2 / G0, mag_noise, accel_comp_noise_m_s2,
                            accel_nogps_factor, meas_period_s, gps_timeout_s, att0_sigma_rad,
                            bias0_sigma_rad_s, align_s, realign_s, gate_acc_rad, gate_mag_rad,
                            gps_delay_s, gps_vel_noise_m_s, accel_noise_m_s2, 1.0 / rate_hz, acc_gate_sigma,
                            max(1, int(realign_n)), quiet_rate_rad_s, quiet_acc_m_s2, reset_sigma_rad,
                            nm * mag_ref_scale, mag_offset_sigma, mag_offset_rw)
        super().__init__(params, rate_hz=rate_hz, max_dt_s=max_dt_s)
        self._gps_pending = None
        self._now = -1

    def _init(self, p, gyro, accel, mag, reset=None):
        s = mekf_init(p, gyro, accel, mag, reset, int(self._now))
        g = self._gps_pending if self.state is None else None
        if g is not None:
            s = s._replace(a_n=g.a_n, gps_t_us=g.gps_t_us, gps_v=g.gps_v, gps_prev2=g.gps_prev2,
                           gps_seen=g.gps_seen)
        return s

    def update(self, t_us, gyro_b_rad_s, accel_b_m_s2, mag_b):
        try:
            self._now = int(t_us)
        except (TypeError, ValueError, OverflowError):
            pass
        return super().update(t_us, gyro_b_rad_s, accel_b_m_s2, mag_b)

    def reset(self, quat, gyro_bias_b_rad_s=(0.0, 0.0, 0.0)) -> None:
        old = self.state
        super().reset(quat, gyro_bias_b_rad_s)
        if old is not None:                                     # keep the GPS history across a reset
            self._gps_pending = old

    def _step(self, p, s, dt, gyro, accel, mag):
        return mekf_step(p, s, dt, gyro, accel, mag, int(self._now))

    _output = staticmethod(mekf_output)

    def update_gps_velocity(self, t_us: int, vel_n_m_s) -> None:
        """NED velocity (m/s) from GPS at 4-5 Hz, ``gps_delay_s`` old; bad fixes (NaN/inf, time going back) are ignored."""
        try:
            t = int(t_us)
            v = tuple(float(x) for x in vel_n_m_s)
        except (TypeError, ValueError, OverflowError):
            return
        if len(v) != 3 or not all(math.isfinite(x) for x in v):
            return
        base = self.state if self.state is not None else self._gps_pending
        if base is None:
            base = mekf_blank(self.params)
        new = mekf_gps(self.params, base, t, v)
        if self.state is not None:
            self.state = new
        else:
            self._gps_pending = new
