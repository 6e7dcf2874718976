"""Attitude determination from gravity and magnetic vectors (report sections II-IV). Pure math: no I/O.

Static solvers (pure functions, one sample or N samples, scalar-last quaternions, T_IB = A(q)):
``tilt_compass``, ``triad``, ``q_method``, ``quest``.  Recursive filters and wrapped static
solvers: ``make_estimator(EST_TYPE.X, rate_hz=..., mag_ref_ned=..., declination_rad=..., **gains)``
returns an ``Estimator`` with ``update``, ``update_gps_velocity`` and ``reset``.
"""
from __future__ import annotations

from ._inputs import EstimationInputError
from .estimator import Estimator
from .gyro_tilt_compass import GyroTiltCompass
from .mekf_estimator import Mekf
from .prefilter import ACCEL_TAU_S, GYRO_TAU_S, MAG_TAU_S, FirstOrderLag, lag_filter
from .q_method import davenport_K, q_method, wahba_loss
from .quest import quest
from .quest_pseudo import QuestPseudo
from .rotations import (dcm_to_euler, dcm_to_quat, euler_to_dcm, euler_to_quat, quat_angle_between,
                        quat_mul, quat_to_dcm, quat_to_euler)
from .static import StaticEstimator
from .tilt_compass import tilt_compass, tilt_compass_euler
from .triad import triad, triad_dcm
from .types import EST_NAMES, EST_TYPE, AttitudeEstimate

__all__ = [
    "AttitudeEstimate", "EST_TYPE", "EST_NAMES", "Estimator", "make_estimator", "EstimationInputError",
    "tilt_compass", "tilt_compass_euler", "triad", "triad_dcm", "q_method", "quest", "davenport_K", "wahba_loss",
    "FirstOrderLag", "lag_filter", "ACCEL_TAU_S", "MAG_TAU_S", "GYRO_TAU_S",
    "StaticEstimator", "GyroTiltCompass", "QuestPseudo", "Mekf",
    "quat_to_dcm", "dcm_to_quat", "euler_to_dcm", "dcm_to_euler", "euler_to_quat", "quat_to_euler",
    "quat_mul", "quat_angle_between",
]


def make_estimator(est_type: int, *, rate_hz: float, mag_ref_ned, declination_rad: float = 0.0,
                   **gains) -> Estimator:
    """The estimator for ``est_type`` (an EST_TYPE or its integer).

    rate_hz : nominal IMU rate (the autopilot's 120 Hz); gains are converted to keep their time
        constants (see each class).  mag_ref_ned : the NED field (any unit), e.g.
        ``link.geo.magnetic_field_ned_nt``.  declination_rad : east positive.
    gains : keyword gains of the class (StaticEstimator, QuestPseudo, GyroTiltCompass, Mekf);
        an unknown keyword raises TypeError.
    """
    t = EST_TYPE(int(est_type))
    if t in (EST_TYPE.TILT_COMPASS, EST_TYPE.TRIAD, EST_TYPE.Q_METHOD, EST_TYPE.QUEST):
        return StaticEstimator(t, rate_hz=rate_hz, mag_ref_ned=mag_ref_ned, declination_rad=declination_rad,
                               **gains)
    cls = {EST_TYPE.QUEST_PSEUDO: QuestPseudo, EST_TYPE.GYRO_TILT_COMPASS: GyroTiltCompass,
           EST_TYPE.MEKF: Mekf}[t]
    return cls(rate_hz=rate_hz, mag_ref_ned=mag_ref_ned, declination_rad=declination_rad, **gains)
