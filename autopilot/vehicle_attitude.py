"""The vehicle's attitude: the EST_TYPE estimator after a fast initial alignment, switchable in flight.

A collaborator of :class:`autopilot.vehicle.Vehicle` with its own state.  At
start (and again at the first GPS fix, with that place's declination and
field) a fast gyro-compensated tilt/compass aligns for ``ALIGN_US``; then the
configured estimator takes over from that attitude (PX4: "attitude not
converged" until then).  A change of EST_TYPE switches jolt-free.  Invalid
samples are remembered: the failsafe and the pre-arm check read them.
"""
from __future__ import annotations

from autopilot import estimation
from autopilot.vehicle_types import Severity
from link import geo

ALIGN_US = 3_000_000            # initial alignment: a fast gyro-compensated tilt/compass, then EST_TYPE
ALIGN_ALPHA = 0.05              # per 120 Hz sample: tau ~0.17 s, so the first noisy sample is forgotten


def estimator_gains(est_type: int, p) -> dict:
    """Estimator constructor arguments from the parameter table (EST_*).

    The static solvers keep the report's 0.125 s accel/mag prefilters (Sec. III,
    Figs. 3-6); EST_ACC_TAU / EST_MAG_TAU apply to the gyro-aided filters, which
    the report ran with the gyro prefilter only (Sec. IV.C).
    """
    E = estimation.EST_TYPE
    est_type = E(est_type)
    if est_type == E.GYRO_TILT_COMPASS:
        return dict(alpha=p["EST_ALPHA"], gyro_tau_s=p["EST_GYRO_TAU"], accel_tau_s=p["EST_ACC_TAU"],
                    mag_tau_s=p["EST_MAG_TAU"])
    if est_type == E.QUEST_PSEUDO:
        w = p["EST_W_PSEUDO"]
        return dict(weights=(p["EST_W_GRAV"], p["EST_W_MAG"]), pseudo_weights=(w / 2.0, w / 2.0),
                    gyro_tau_s=p["EST_GYRO_TAU"], accel_tau_s=p["EST_ACC_TAU"], mag_tau_s=p["EST_MAG_TAU"])
    if est_type == E.MEKF:          # the magnetometer reads gauss, the WMM reference is in nT
        return dict(mag_ref_scale=1e-5 if p["EST_MAG_LEARN"] else 0.0)
    return dict(gyro_tau_s=p["EST_GYRO_TAU"])


class Attitude:
    def __init__(self, vehicle):
        self.v = vehicle                   # the parameters, the rate, say()
        self.est_type = int(vehicle.p["EST_TYPE"])
        self.declination = 0.0
        self.mag_ref = (1.0, 0.0, 0.0)     # the WMM field at home, NED nT
        self.estimate: estimation.AttitudeEstimate | None = None    # the last valid one
        self.invalid_since: int | None = None    # invalid samples since then
        self.invalid_last_us: int | None = None  # the last sample the estimator flagged invalid
        self.align_until_us: int | None = None
        self.start_alignment()

    @property
    def aligned(self) -> bool:
        """The initial alignment is over and EST_TYPE flies."""
        return self.align_until_us == 0

    def start_alignment(self) -> None:
        """Align with a fast tilt/compass before the configured estimator takes over."""
        self.estimator = estimation.make_estimator(
            estimation.EST_TYPE.GYRO_TILT_COMPASS, rate_hz=self.v.rate_hz, mag_ref_ned=self.mag_ref,
            declination_rad=self.declination, alpha=ALIGN_ALPHA, gyro_tau_s=0.0)
        self.align_until_us = None       # set from the first sample's time

    def set_place(self, lat_deg: float, lon_deg: float, alt_m: float) -> None:
        """Home is known: its declination and field, and the alignment again."""
        self.declination = geo.declination_rad(lat_deg, lon_deg, alt_m)
        self.mag_ref = tuple(float(c) for c in geo.magnetic_field_ned_nt(lat_deg, lon_deg, alt_m))
        self.start_alignment()

    def _make(self, est_type: int):
        return estimation.make_estimator(est_type, rate_hz=self.v.rate_hz, mag_ref_ned=self.mag_ref,
                                         declination_rad=self.declination, **estimator_gains(est_type, self.v.p))

    def restart(self, quat, gyro_bias) -> None:
        """A new estimator of the current type from this attitude and bias (new MAG_OFS_* in flight)."""
        new = self._make(self.est_type)
        new.reset(quat, gyro_bias)
        self.estimator = new

    def switch(self, est_type: int, announce: bool = True) -> None:
        """Jolt-free switch: the new estimator starts from the current attitude and bias."""
        if not self.aligned:              # still aligning: the new type takes over when that is done
            self.est_type = est_type
            return
        new = self._make(est_type)
        if self.estimate is not None and self.estimate.valid:
            new.reset(self.estimate.quat, self.estimate.gyro_bias_b_rad_s)
        if announce:
            self.v.say(f"estimator {estimation.EST_TYPE(est_type).name}", Severity.INFO)
        self.estimator, self.est_type = new, est_type

    def step(self, t_us: int, gyro, accel, mag):
        """One sample; returns the estimate if valid, else None (the sample is remembered as invalid).
        An exception from the estimator is the caller's to count; the sample is invalid then too."""
        if self.align_until_us is None:
            self.align_until_us = t_us + ALIGN_US
        elif self.align_until_us and t_us >= self.align_until_us and self.estimate is not None:
            self.align_until_us = 0
            self.switch(self.est_type, announce=False)
        est = None
        try:
            est = self.estimator.update(t_us, gyro, accel, mag)
        finally:
            if est is not None and est.valid:
                self.estimate, self.invalid_since = est, None
            else:
                self.invalid_last_us = t_us
                if self.invalid_since is None:
                    self.invalid_since = t_us
        return est if est is not None and est.valid else None
