"""The estimator contract: the estimate every estimator returns and the EST_TYPE selector."""
from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

__all__ = ["AttitudeEstimate", "EST_TYPE", "EST_NAMES"]


class AttitudeEstimate(NamedTuple):
    """One attitude estimate (immutable; a NamedTuple: one is built every sample, at a fifth of a frozen
    dataclass's cost; ``est._replace(...)`` for a changed copy).

    t_us : sample time (integer microseconds, the sensor sample's ``time_usec``).
    quat : scalar-last (x, y, z, w) with T_IB = A(q) (NED -> FRD), q4 >= 0 not guaranteed.
    euler_rad : (roll, pitch, yaw), 3-2-1, yaw the TRUE heading (declination applied, erratum E12).
    rates_b_rad_s : body rates (p, q, r) after the estimator's prefilter / bias removal.
    gyro_bias_b_rad_s : the estimated gyro bias (zeros for estimators that do not estimate it).
    valid : False when this sample was rejected (NaN/inf, zero vector, non-monotonic time) or no
        good sample has been seen yet; the fields then hold the last good state.
    """
    t_us: int
    quat: tuple[float, float, float, float]
    euler_rad: tuple[float, float, float]
    rates_b_rad_s: tuple[float, float, float]
    gyro_bias_b_rad_s: tuple[float, float, float]
    valid: bool


class EST_TYPE(IntEnum):
    """Estimator selector (the EST_TYPE parameter)."""
    TILT_COMPASS = 0
    TRIAD = 1
    Q_METHOD = 2
    QUEST = 3
    QUEST_PSEUDO = 4
    GYRO_TILT_COMPASS = 5
    MEKF = 6


# names used in logs, results.json and estimates.npz (interfaces.md section 8)
EST_NAMES = {
    EST_TYPE.TILT_COMPASS: "tilt_compass",
    EST_TYPE.TRIAD: "triad",
    EST_TYPE.Q_METHOD: "q_method",
    EST_TYPE.QUEST: "quest",
    EST_TYPE.QUEST_PSEUDO: "quest_pseudo",
    EST_TYPE.GYRO_TILT_COMPASS: "gyro_tilt_compass",
    EST_TYPE.MEKF: "mekf",
}
