"""Heading lock, 12 Hz (report Sec. VI.C, Fig. 17 and the appendix).

``psi_error = wrap(psi_des - psi)`` to +-pi (the appendix's "saturated with pi"),
limited to +-Yaw_error_MAX = 1.57 rad, then a PID with the measured yaw rate
``r`` as the D term gives ``Opt_Tail``, limited to +-Opt_tail_MAX = 0.125 (erratum
A3: the printed rows test ``Int_err``; ``Opt_Tail`` is meant), then the Tail Switch
glitch filter (``tail_switch = 1.75 * 0.125``).

Sign: ``opt_tail > 0`` commands a positive (nose-right, clockwise seen from above)
yaw moment, i.e. it turns toward a positive heading error.  The tail servo value is
``TAIL_TRIM + opt_tail`` (the trim carries the main-rotor torque); a plant whose
tail servo acts the other way is served by ``SERVO4_REV``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .swash import clamp

from .. import params as _params

_D = _params.defaults()   # the tuned defaults live in autopilot/params.py (one definition)

HDG_ERR_MAX_RAD = 1.57            # App.: "Psi_error(i) = 1.57 if > 1.57" (rad, as printed)
TAIL_MAX = 0.125                  # App.: "Opt_Tail(i) = 0.125" (servo travel; A3)
TAIL_SWITCH = 1.75 * 0.125        # App. Tail Switch: "tail_switch = 1.75 * 0.125" = 0.21875


@dataclass(frozen=True, slots=True)
class HeadingGains:
    kp: float = _D["HDG_KP"]              # HDG_KP, tail per rad
    ki: float = _D["HDG_KI"]              # HDG_KI, tail per rad s
    kd: float = _D["HDG_KD"]              # HDG_KD, tail per rad/s of yaw rate
    err_max_rad: float = _D["HDG_ERR_MAX"]   # HDG_ERR_MAX
    int_max: float = _D["HDG_INT_MAX"]         # HDG_INT_MAX, tail authority of the integrator
    tail_max: float = _D["TAIL_MAX"]    # TAIL_MAX
    tail_switch: float = _D["TAIL_SWITCH"]       # TAIL_SWITCH
    switch_hold_max: int = int(_D["TAIL_SW_HOLD"])      # TAIL_SW_HOLD: at most this many rejected samples in a row


@dataclass(frozen=True, slots=True)
class HeadingState:
    int_psi: float = 0.0          # integral of the heading error, rad s
    opt_tail_prev: float = 0.0    # Opt_Tail(i-1)
    held: int = 0                 # consecutive samples the Tail Switch has rejected


def wrap_heading_error(err_rad: float) -> float:
    """Appendix: ``Psi_error -= 6.28319 if > PI``, ``+= 6.28319 if < -PI`` (A4: the "= PI" row is a no-op).

    A single +-2 pi step as printed only suffices for |err| < 3 pi; we wrap fully.
    A non-finite error stays NaN (``math.remainder`` raises on an infinity).
    """
    return math.remainder(err_rad, 2.0 * math.pi) if math.isfinite(err_rad) else math.nan


def heading_error(psi_des_rad: float, psi_rad: float, err_max_rad: float = HDG_ERR_MAX_RAD) -> float:
    """Wrapped to +-pi, then limited to +-1.57 (A4: plain clamp)."""
    return clamp(wrap_heading_error(psi_des_rad - psi_rad), -err_max_rad, err_max_rad)


def opt_tail_limit(opt_tail: float, tail_max: float = TAIL_MAX) -> float:
    """``Opt_Tail`` limited to +-0.125, per erratum A3 (the printed condition tests Int_err)."""
    return clamp(opt_tail, -tail_max, tail_max)


def tail_switch(opt_tail: float, opt_tail_prev: float, held: int, switch: float = TAIL_SWITCH,
                hold_max: int = 2) -> tuple[float, int]:
    """Appendix Tail Switch: ``if |Opt_Tail(i) - Opt_Tail(i-1)| > tail_switch: Opt_Tail(i) = Opt_Tail(i-1)``.

    As printed a genuine full-travel reversal (0.25 > 0.21875) would be rejected for
    ever, since the comparison is with the held value; so after ``hold_max`` rejected
    samples in a row the new value is accepted (a glitch lasts one or two samples).
    Returns ``(opt_tail, held)``.
    """
    if abs(opt_tail - opt_tail_prev) > switch and held < hold_max:
        return opt_tail_prev, held + 1
    return opt_tail, 0


def heading_step(state: HeadingState, psi_des_rad: float, psi_rad: float, r_rad_s: float,
                 g: HeadingGains, dt: float, hold_integral: bool = False
                 ) -> tuple[HeadingState, dict[str, float]]:
    """One 12 Hz heading-lock update -> ``opt_tail`` and its components.

    A non-finite heading target, heading or yaw rate holds the last output and the state
    (``hdg_hold = 1``), as the other blocks do for non-finite inputs.
    """
    if not (math.isfinite(psi_des_rad) and math.isfinite(psi_rad) and math.isfinite(r_rad_s)):
        return state, {"psi_err": 0.0, "int_psi": state.int_psi, "hdg_p": 0.0, "hdg_i": g.ki * state.int_psi,
                       "hdg_d": 0.0, "opt_tail": state.opt_tail_prev, "tail_sat": 0.0,
                       "tail_held": float(state.held), "hdg_hold": 1.0}
    err = heading_error(psi_des_rad, psi_rad, g.err_max_rad)
    integ = state.int_psi
    p, d = g.kp * err, -g.kd * r_rad_s
    raw = p + g.ki * integ + d
    if not hold_integral and g.ki > 0.0 and abs(raw) < g.tail_max:
        lim = g.int_max / g.ki
        integ = clamp(integ + err * dt, -lim, lim)
    i = g.ki * integ
    raw = p + i + d
    lim_val = opt_tail_limit(raw, g.tail_max)
    out_val, held = tail_switch(lim_val, state.opt_tail_prev, state.held, g.tail_switch,
                                g.switch_hold_max)
    out = {"psi_err": err, "int_psi": integ, "hdg_p": p, "hdg_i": i, "hdg_d": d,
           "opt_tail": out_val, "tail_sat": float(lim_val != raw), "tail_held": float(held)}
    return HeadingState(integ, out_val, held), out
