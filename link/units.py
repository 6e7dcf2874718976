"""The one place where MAVLink's units and quaternion order meet minirotor's SI, scalar-last world.

Inside minirotor every quaternion is scalar-last ``[x, y, z, w]`` (the report's
``[q1, q2, q3, q4]``, eq. 17, and scipy's order) and ``T_IB = A(q)`` maps
inertial (NED) components to body (FRD) components (eq. 16).  MAVLink messages
(ATTITUDE_QUATERNION, SIM_STATE, HIL_STATE_QUATERNION) carry ``[w, x, y, z]``.
Convert here, at the MAVLink edge, and nowhere else (interfaces.md section 5).

MAVLink quaternions describe the body-to-NED rotation (Hamilton, scalar first).
For unit quaternions that rotation's Hamilton quaternion has the same four
numbers as the Shuster quaternion of ``T_IB``: ``A(q) = R_hamilton(q)^T``.
So reordering is the whole conversion; no conjugate is taken.
"""
from __future__ import annotations

import math

import numpy as np

FT_M = 0.3048                      # metres per international foot
G0_M_S2 = 9.80665                  # standard gravity
GAUSS_PER_NT = 1e-5                # 1 G = 1e5 nT
HPA_PER_PA = 1e-2
DEGE7 = 1e7


def quat_to_mavlink(q_xyzw) -> np.ndarray:
    """Scalar-last ``[x, y, z, w]`` (inside) -> MAVLink ``[w, x, y, z]``; works on (4,) or (N, 4)."""
    q = np.asarray(q_xyzw, dtype=float)
    return np.concatenate([q[..., 3:4], q[..., 0:3]], axis=-1)


def quat_to_mavlink_floats(q_xyzw) -> tuple[float, float, float, float]:
    """:func:`quat_to_mavlink` of one quaternion, as four floats (no array: the per-sample HIL path)."""
    x, y, z, w = q_xyzw
    return float(w), float(x), float(y), float(z)


def quat_from_mavlink(q_wxyz) -> np.ndarray:
    """MAVLink ``[w, x, y, z]`` -> scalar-last ``[x, y, z, w]`` (inside); works on (4,) or (N, 4)."""
    q = np.asarray(q_wxyz, dtype=float)
    return np.concatenate([q[..., 1:4], q[..., 0:1]], axis=-1)


def deg_to_e7(deg: float) -> int:
    """Degrees -> MAVLink degE7 integer (rounded, not truncated)."""
    return int(round(deg * DEGE7))


def e7_to_deg(e7: int) -> float:
    return e7 / DEGE7


def m_to_mm(m: float) -> int:
    return int(round(m * 1000.0))


def mm_to_m(mm: int) -> float:
    return mm / 1000.0


def m_to_cm(m: float) -> int:
    return int(round(m * 100.0))


def rad_to_cdeg(rad: float) -> int:
    """Radians -> centidegrees (MAVLink headings, VFR_HUD etc.)."""
    return int(round(math.degrees(rad) * 100.0))


def wrap_pi(angle_rad):
    """Wrap an angle (scalar or array) to [-pi, pi)."""
    return (np.asarray(angle_rad) + math.pi) % (2.0 * math.pi) - math.pi


def wrap_2pi(angle_rad):
    """Wrap an angle (scalar or array) to [0, 2 pi)."""
    return np.asarray(angle_rad) % (2.0 * math.pi)
