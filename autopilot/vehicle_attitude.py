"""The vehicle's attitude: the EST_TYPE estimator after a fast initial alignment, switchable in flight.

A collaborator of :class:`autopilot.vehicle.Vehicle` with its own state.  At
start (and again at the first GPS fix, with that place's declination and
field) a fast gyro-compensated tilt/compass aligns for ``ALIGN_US``; then the
configured estimator takes over from that attitude (PX4: "attitude not
converged" until then).  A change of EST_TYPE switches jolt-free.  Invalid
samples are remembered: the failsafe and the pre-arm check read them.

The compass check at arming (EST_MAG_CHECK): the field strength, averaged over
``FIELD_TAU_S``, against the WMM's (PX4's COM_ARM_MAG_STR).  An uncalibrated hard
iron reads 1.09-1.27 |B| at every heading on the ``typical`` plant, a calibrated
compass within 2 %.  Off by more than EST_MAG_CHECK, the vehicle flies the MEKF
with body-field states, which learns the offset in flight (docs/estimators.md),
instead of EST_TYPE, and says so; the next arming with a consistent compass (after
PREFLIGHT_CALIBRATION mag) goes back to EST_TYPE.
"""
from __future__ import annotations

from autopilot import estimation
from autopilot.vehicle_types import Severity
from link import geo

ALIGN_US = 3_000_000            # initial alignment: a fast gyro-compensated tilt/compass, then EST_TYPE
ALIGN_ALPHA = 0.05              # per 120 Hz sample: tau ~0.17 s, so the first noisy sample is forgotten
FIELD_TAU_S = 1.0               # the compass check's average of the field strength
NT_TO_GAUSS = 1e-5              # the WMM reference is in nT, the magnetometer reads gauss


def compass_uncalibrated(field_ratio: float | None, tol: float) -> bool:
    """The mean field strength over the WMM's is off 1 by more than ``tol`` (0: no check)."""
    return tol > 0.0 and field_ratio is not None and abs(field_ratio - 1.0) > tol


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
    if est_type == E.MEKF:
        return dict(mag_ref_scale=NT_TO_GAUSS if p["EST_MAG_LEARN"] else 0.0)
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
        self.field_ratio: float | None = None   # mean |mag| over the WMM's |B| (None before the place is known)
        self._field_ref: float | None = None    # the WMM's |B|, gauss
        self.compass_fallback = False           # flying the MEKF because the compass check failed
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
        self._field_ref = sum(c * c for c in self.mag_ref) ** 0.5 * NT_TO_GAUSS
        self.field_ratio = None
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
        self.compass_fallback = False
        if not self.aligned:              # still aligning: the new type takes over when that is done
            self.est_type = est_type
            return
        new = self._make(est_type)
        if self.estimate is not None and self.estimate.valid:
            new.reset(self.estimate.quat, self.estimate.gyro_bias_b_rad_s)
        if announce:
            self.v.say(f"estimator {estimation.EST_TYPE(est_type).name}", Severity.INFO)
        self.estimator, self.est_type = new, est_type

    def check_compass(self, tol: float) -> None:
        """At arming: fly the MEKF with body-field states when the compass check fails, EST_TYPE when it passes."""
        p = self.v.p
        E = estimation.EST_TYPE
        if compass_uncalibrated(self.field_ratio, tol) and p["EST_MAG_LEARN"]:
            if self.est_type != E.MEKF:
                self.switch(E.MEKF, announce=False)
                self.compass_fallback = True
                self.v.say(f"compass not calibrated (field {self.field_ratio:.2f} x the WMM's): flying the MEKF, "
                           "which learns the offset; calibrate with PREFLIGHT_CALIBRATION mag", Severity.WARNING)
        elif self.compass_fallback:
            self.compass_fallback = False
            self.switch(int(p["EST_TYPE"]))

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
                if self._field_ref:               # the estimator accepted mag: 3 finite numbers, not zero
                    r = (mag[0] * mag[0] + mag[1] * mag[1] + mag[2] * mag[2]) ** 0.5 / self._field_ref
                    f = self.field_ratio
                    self.field_ratio = r if f is None else f + (r - f) / (FIELD_TAU_S * self.v.rate_hz)
            else:
                self.invalid_last_us = t_us
                if self.invalid_since is None:
                    self.invalid_since = t_us
        return est if est is not None and est.valid else None
