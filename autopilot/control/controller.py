"""``FlightController``: the thin, pure class the vehicle calls, over the appendix blocks.

Block diagram (report Fig. 13), one call each from the scheduler's rate table::

    run_4hz   GPS NED position (+ velocity) , target
                -> position_filter_step  (MAG distance, Eqn. 1-2 velocity, V_MAX,
                                          Eqn. 3-4 forgetting integral, Int_err limit)
    run_12hz  estimate (roll, pitch, yaw, rates), baro altitude, Setpoint, params
                -> desired_attitude      (eqs. 48-50, A5/A6/A7; or the sticks)
                -> attitude_step         (inner roll/pitch loops + bias) -> u_lat, u_lon
                -> altitude_step         (alt PID, 30 ft / 75 limits)    -> u_col
                -> link.swashplate.mix_limited -> ch1, ch2, ch6, saturated
                -> heading_step          (wrap, 1.57, PID, 0.125, Tail Switch) -> tail ch4
                -> throttle_step         (spool-up ramp, governor)        -> throttle ch3
                -> servo calibration     (SERVOn_TRIM/MIN/MAX/REV)

It holds only the explicit state of those pure steps (``ControllerState``, frozen)
and reads no clock: time is the plant's sensor time ``t_us`` (integer microseconds).
Parameters are passed in on every call (a dict of the parameter store's values;
missing names take ``autopilot.params`` defaults), so a change takes effect at the
next loop run.

Frames: local NED at home for positions (m), altitude up-positive above home (m,
the same datum for ``baro_alt_m`` and ``Setpoint.alt_m``), headings true, radians.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any, Mapping

from link import swashplate

from .. import params as P
from .heading import HeadingGains, HeadingState, heading_step, wrap_heading_error
from .position_filter import (PosFilterGains, PosFilterInputs, PosFilterOutput, PosFilterState,
                              position_filter_step)
from .swash import (AltitudeGains, AltitudeState, AttitudeGains, AttitudeState, DesiredAttitudeGains,
                    altitude_step, attitude_step, clamp, climb_rate_filter, desired_attitude)
from .throttle import ThrottleGains, ThrottleState, throttle_step

NAN = float("nan")


class Horizontal(IntEnum):
    POSITION = 0      # hover at / fly to Setpoint.pos_ne_m (POSCTL, AUTO.*, OFFBOARD): Figs. 15-16
    ATTITUDE = 1      # roll / pitch from Setpoint.roll_rad / pitch_rad (STABILIZED, ALTCTL, GPS lost)


class Vertical(IntEnum):
    ALTITUDE = 0      # hold Setpoint.alt_m; the target moves there at most at |climb_rate_m_s| (NaN: steps)
    CLIMB_RATE = 1    # the altitude target moves at climb_rate_m_s (signed, up +) from where it is (ALTCTL stick)
    COLLECTIVE = 2    # Setpoint.collective straight to the plate (STABILIZED)


class Yaw(IntEnum):
    HEADING = 0       # hold Setpoint.heading_rad (Fig. 17)
    RATE = 1          # the heading target turns at yaw_rate_rad_s (stick); Fig. 17 holds it


@dataclass(frozen=True, slots=True)
class Setpoint:
    """What the flight mode asks of the controller; every mode is a combination of the three axes.

    ========================  =====================================================================
    mode                      Setpoint
    ========================  =====================================================================
    POSCTL / AUTO.LOITER      ``Setpoint.hover(n, e, alt, heading)``
    AUTO.MISSION / OFFBOARD   ``hover(wp_n, wp_e, wp_alt, heading, speed_max_m_s=NAV_SPEED_MAX,
                              climb_rate_m_s=...)``: the MAG block (and speed_max) limit the approach
    AUTO.TAKEOFF              ``hover(n, e, MIS_TAKEOFF_ALT, heading, climb_rate_m_s=MIS_TKO_SPEED)``
    AUTO.LAND                 ``hover(n, e, -100.0, heading, climb_rate_m_s=LAND_SPEED)`` (the target
                              descends at LAND_SPEED; the mode detects touch-down and disarms)
    ALTCTL                    ``Setpoint.altitude_hold(roll, pitch, yaw_rate, climb_rate)``
    STABILIZED                ``Setpoint.stabilized(roll, pitch, yaw_rate, collective)``
    disarmed                  ``Setpoint(armed=False)``
    ========================  =====================================================================
    """
    horizontal: Horizontal = Horizontal.POSITION
    pos_ne_m: tuple[float, float] = (0.0, 0.0)   # target north, east, m (local NED at home)
    speed_max_m_s: float = NAN          # approach speed limit (NaN: NAV_SPEED_MAX; inf: only the MAG block)
    roll_rad: float = 0.0               # ATTITUDE: desired roll (+ right wing down) relative to ROLL_TRIM
    pitch_rad: float = 0.0              # ATTITUDE: desired pitch (+ nose up)
    vertical: Vertical = Vertical.ALTITUDE
    alt_m: float = 0.0                  # ALTITUDE: target altitude above home, up +
    climb_rate_m_s: float = NAN         # ALTITUDE: |max rate| of the moving target; CLIMB_RATE: signed rate
    collective: float = 0.0             # COLLECTIVE: plate collective -1..1 (+ more thrust)
    yaw: Yaw = Yaw.HEADING
    heading_rad: float = 0.0            # HEADING: true heading, rad
    yaw_rate_rad_s: float = 0.0         # RATE: + nose right
    armed: bool = True                  # False: throttle 0, plate at COL_GROUND, integrators reset

    @staticmethod
    def hover(n_m: float, e_m: float, alt_m: float, heading_rad: float, *, speed_max_m_s: float = NAN,
              climb_rate_m_s: float = NAN) -> "Setpoint":
        return Setpoint(Horizontal.POSITION, (float(n_m), float(e_m)), speed_max_m_s,
                        vertical=Vertical.ALTITUDE, alt_m=float(alt_m), climb_rate_m_s=climb_rate_m_s,
                        yaw=Yaw.HEADING, heading_rad=float(heading_rad))

    @staticmethod
    def altitude_hold(roll_rad: float, pitch_rad: float, yaw_rate_rad_s: float,
                      climb_rate_m_s: float = 0.0) -> "Setpoint":
        return Setpoint(Horizontal.ATTITUDE, roll_rad=roll_rad, pitch_rad=pitch_rad,
                        vertical=Vertical.CLIMB_RATE, climb_rate_m_s=climb_rate_m_s,
                        yaw=Yaw.RATE, yaw_rate_rad_s=yaw_rate_rad_s)

    @staticmethod
    def stabilized(roll_rad: float, pitch_rad: float, yaw_rate_rad_s: float, collective: float) -> "Setpoint":
        return Setpoint(Horizontal.ATTITUDE, roll_rad=roll_rad, pitch_rad=pitch_rad,
                        vertical=Vertical.COLLECTIVE, collective=collective,
                        yaw=Yaw.RATE, yaw_rate_rad_s=yaw_rate_rad_s)


@dataclass(frozen=True, slots=True)
class ControlOutput:
    """One 12 Hz result.  Servo values -1..1 (interfaces.md 7), throttle 0..1."""
    swash: tuple[float, float, float]   # ch1, ch2, ch6 (link.swashplate order), after servo calibration
    tail: float                          # ch4
    throttle: float                      # ch3
    saturated: bool                      # mixer, cyclic, tilt or collective limit hit (integrators held)
    telemetry: dict[str, float] = field(default_factory=dict)   # names <= 10 chars (NAMED_VALUE_FLOAT)
    spooled: bool = False                # the rotor is at the governor speed; the loops are flying

    def to_command(self, t_us: int, armed: bool = True):
        """-> ``link.hil.ActuatorCommand`` (imported here: link.hil pulls in the MAVLink codec)."""
        from link.hil import ActuatorCommand
        return ActuatorCommand(t_us=int(t_us), swash=self.swash, tail=self.tail, throttle=self.throttle,
                               armed=armed)


# The report's "selected variables of the control algorithm" (Sec. VI.E), streamed with TLM_NVF_SEL = 1.
REPORT_SELECTED = ("phi_true", "theta_true", "phi_err", "theta_err", "alt_err", "psi_err",
                   "int_err", "int_alt", "int_psi", "opt_tail", "d_lat", "d_lon")


@dataclass(frozen=True, slots=True)
class Gains:
    """Every block's gains, built from a parameter mapping (defaults from autopilot.params)."""
    pos: PosFilterGains
    des: DesiredAttitudeGains
    att: AttitudeGains
    alt: AltitudeGains
    hdg: HeadingGains
    thr: ThrottleGains
    col_ground: float
    tail_trim: float
    tail_col_ff: float
    speed_max_m_s: float
    pos_hz: float
    att_hz: float
    servo: tuple[tuple[float, float, float, bool], ...]   # (trim, min, max, rev) for ch1, ch2, ch4, ch6

    @staticmethod
    def from_params(params: Mapping[str, float] | None = None) -> "Gains":
        d = P.defaults()
        if params:
            d.update({k: float(v) for k, v in params.items() if k in d})
        servo = tuple((d[f"SERVO{c}_TRIM"], d[f"SERVO{c}_MIN"], d[f"SERVO{c}_MAX"], d[f"SERVO{c}_REV"] >= 0.5)
                      for c in (1, 2, 4, 6))
        return Gains(
            pos=PosFilterGains(d["POS_MAG_MAX"], d["POS_DEADBAND"], d["POS_INT_SCALE"], d["POS_V_MAX"],
                               d["POS_FORGET"], d["POS_INT_MAX"], d["POS_VEL_FILT"]),
            des=DesiredAttitudeGains(d["POS_KP"], d["POS_KD"], d["POS_KI"], d["ROLL_TRIM"], d["ATT_TILT_MAX"]),
            att=AttitudeGains(d["ATT_KP"], d["ATT_KD"], d["ATT_KI"], d["ATT_INT_MAX"], d["ATT_LAT_BIAS"],
                              d["ATT_LON_BIAS"], d["ATT_CYC_MAX"]),
            alt=AltitudeGains(d["ALT_KP"], d["ALT_KI"], d["ALT_KD"], d["ALT_ERR_MAX"], d["ALT_INT_MAX"],
                              d["COL_HOVER"], d["COL_MIN"], d["COL_MAX"], d["ALT_RATE_TAU"]),
            hdg=HeadingGains(d["HDG_KP"], d["HDG_KI"], d["HDG_KD"], d["HDG_ERR_MAX"], d["HDG_INT_MAX"],
                             d["TAIL_MAX"], d["TAIL_SWITCH"], int(d["TAIL_SW_HOLD"])),
            thr=ThrottleGains(d["THR_GOV"], d["THR_IDLE"], d["THR_SPOOL_S"]),
            col_ground=d["COL_GROUND"], tail_trim=d["TAIL_TRIM"], tail_col_ff=d["TAIL_COL_FF"],
            speed_max_m_s=d["NAV_SPEED_MAX"], pos_hz=d["CTL_POS_HZ"], att_hz=d["CTL_ATT_HZ"], servo=servo)


def servo_out(x: float, trim: float, lo: float, hi: float, rev: bool) -> float:
    """Servo calibration: reverse, add trim, clamp to the travel limits."""
    return clamp((-x if rev else x) + trim, lo, hi)


@dataclass(frozen=True, slots=True)
class ControllerState:
    pos: PosFilterState = PosFilterState()
    pos_out: PosFilterOutput = PosFilterOutput()
    att: AttitudeState = AttitudeState()
    alt: AltitudeState = AltitudeState()
    hdg: HeadingState = HeadingState()
    thr: ThrottleState = ThrottleState()
    alt_ref_m: float = NAN           # the moving altitude target
    psi_ref_rad: float = NAN         # the heading target (yaw-rate modes turn it)
    t4_us: int | None = None
    t12_us: int | None = None
    saturated: bool = False          # last 12 Hz run: anti-windup for the next runs
    climb_meas_m_s: float = NAN      # last GPS climb rate (up +), from run_4hz


def _dt(t_us: int, t_prev: int | None, rate_hz: float) -> float:
    nominal = 1.0 / rate_hz
    if t_prev is None:
        return nominal
    return clamp((t_us - t_prev) * 1e-6, 0.25 * nominal, 4.0 * nominal)


def _finite(*xs: float) -> bool:
    return all(math.isfinite(x) for x in xs)


def setpoint_finite(sp: Setpoint) -> bool:
    """Every number the setpoint's axes use is finite (``speed_max_m_s`` and ``climb_rate_m_s`` may be
    NaN = default or +inf = no limit, as documented on :class:`Setpoint`)."""
    try:
        xs = [sp.collective if sp.vertical == Vertical.COLLECTIVE else sp.alt_m,
              sp.heading_rad if sp.yaw == Yaw.HEADING else sp.yaw_rate_rad_s]
        xs += list(sp.pos_ne_m) if sp.horizontal == Horizontal.POSITION else [sp.roll_rad, sp.pitch_rad]
        return _finite(*map(float, xs))
    except (TypeError, ValueError):
        return False


class FlightController:
    """Thin holder of ``ControllerState`` over the pure steps; see the module docstring."""

    def __init__(self, params: Mapping[str, float] | None = None, *, airborne: bool = False):
        """``airborne=True``: the rotor is already at speed (a start in the air, an autopilot restart
        in flight): no spool-up ramp, the loops fly from the first run."""
        self._params: Mapping[str, float] | None = params
        self._gains_for: tuple | None = None      # (a copy of the parameters, their Gains)
        self.reset(airborne=airborne)

    def _gains(self) -> Gains:
        """Gains of the current parameters, rebuilt only when a parameter changed (comparing is ~100x cheaper)."""
        p = self._params
        c = self._gains_for
        if c is None or c[0] != p:
            c = self._gains_for = (dict(p) if p is not None else None, Gains.from_params(p))
        return c[1]

    def reset(self, *, airborne: bool = False) -> None:
        self.state = ControllerState(thr=ThrottleState(1.0 if airborne else 0.0))
        self._last: ControlOutput | None = None

    # ------------------------------------------------------------------ 4 Hz
    def run_4hz(self, t_us: int, pos_ned_m, vel_ned_m_s, target: Setpoint | tuple | None,
                params: Mapping[str, float] | None = None) -> PosFilterOutput:
        """Position/velocity filter (Fig. 15).  ``pos_ned_m`` (3,) local NED, ``vel_ned_m_s`` (3,) or None.

        ``target``: a Setpoint (its ``pos_ne_m`` when horizontal is POSITION, else none), an
        ``(n, e)`` pair, or None.  Returns the filter output the next 12 Hz runs use.
        """
        if params is not None:
            self._params = params
        g = self._gains()
        s = self.state
        if pos_ned_m is None or not _finite(*map(float, pos_ned_m[:2])):
            return s.pos_out
        if isinstance(target, Setpoint) and not setpoint_finite(target):
            return s.pos_out                       # a non-finite target: hold the last output
        mag_max = None
        if isinstance(target, Setpoint):
            tgt = target.pos_ne_m if target.horizontal == Horizontal.POSITION else None
            v_max = g.speed_max_m_s if math.isnan(target.speed_max_m_s) else target.speed_max_m_s
            if tgt is not None and math.isfinite(v_max) and g.des.kp_rad_m > 0:
                # steady approach speed with the distance saturated: KP d_max = KD v (eqs. 49-50)
                mag_max = max(g.pos.dead_band_m + 0.1, v_max * g.des.kd_rad_m_s / g.des.kp_rad_m)
        else:
            tgt = None if target is None else (float(target[0]), float(target[1]))
        vel = None
        climb = s.climb_meas_m_s
        if vel_ned_m_s is not None and _finite(*map(float, vel_ned_m_s)):
            vel = (float(vel_ned_m_s[0]), float(vel_ned_m_s[1]))
            climb = -float(vel_ned_m_s[2]) if len(vel_ned_m_s) > 2 else NAN
        dt = _dt(t_us, s.t4_us, g.pos_hz)
        inputs = PosFilterInputs((float(pos_ned_m[0]), float(pos_ned_m[1])), tgt, vel,
                                 hold_integral=s.saturated, mag_max_m=mag_max)
        pos, out = position_filter_step(s.pos, inputs, g.pos, dt)
        # every field named (dataclasses.replace costs twice as much); the 12 Hz run keeps the others
        self.state = ControllerState(pos=pos, pos_out=out, att=s.att, alt=s.alt, hdg=s.hdg, thr=s.thr,
                                     alt_ref_m=s.alt_ref_m, psi_ref_rad=s.psi_ref_rad, t4_us=int(t_us),
                                     t12_us=s.t12_us, saturated=s.saturated, climb_meas_m_s=climb)
        return out

    # ------------------------------------------------------------------ 12 Hz
    def run_12hz(self, t_us: int, estimate: Any, baro_alt_m: float, setpoint: Setpoint,
                 params: Mapping[str, float] | None = None) -> ControlOutput:
        """Swash plate control (Fig. 16) and heading lock (Fig. 17) -> servos, tail, throttle.

        ``estimate``: ``autopilot.estimation.AttitudeEstimate`` (uses ``euler_rad`` (roll, pitch,
        yaw) and ``rates_b_rad_s`` (p, q, r), bias-corrected).  A non-finite input (estimate, altitude
        or setpoint) holds the last outputs (``telemetry['ctl_hold'] = 1``).
        """
        if params is not None:
            self._params = params
        g = self._gains()
        s = self.state
        dt = _dt(t_us, s.t12_us, g.att_hz)
        phi, theta, psi = (float(v) for v in estimate.euler_rad)
        p, q, r = (float(v) for v in estimate.rates_b_rad_s)
        baro = float(baro_alt_m)
        if not _finite(phi, theta, psi, p, q, r, baro) or not setpoint_finite(setpoint):
            last = self._last or self._idle_output(g, 0.0, False, {})
            tel = dict(last.telemetry, ctl_hold=1.0)
            return dataclasses.replace(last, telemetry=tel)

        thr_state, throttle, spooled = throttle_step(s.thr, setpoint.armed, g.thr, dt)
        if not setpoint.armed or not spooled:
            # on the ground / spooling up: plate at COL_GROUND, integrators and targets follow the vehicle
            if s.alt.initialized:
                alt_hat, climb = climb_rate_filter(s.alt.alt_hat_m, s.alt.climb_m_s, baro, dt, g.alt.rate_tau_s,
                                                   s.climb_meas_m_s)
            else:
                alt_hat, climb = baro, 0.0
            self.state = dataclasses.replace(
                s, att=AttitudeState(), alt=AltitudeState(alt_hat, climb, 0.0, True), hdg=HeadingState(),
                thr=thr_state, alt_ref_m=alt_hat, psi_ref_rad=psi,
                pos=dataclasses.replace(s.pos, int_lat=0.0, int_lon=0.0), t12_us=int(t_us), saturated=False)
            tel = {"throttle": throttle, "alt_hat": alt_hat, "climb": climb, "spooled": 0.0}
            out = self._idle_output(g, throttle, False, tel)
            self._last = out
            return out

        # ---- heading target
        if setpoint.yaw == Yaw.HEADING:
            psi_ref = float(setpoint.heading_rad)
        else:
            psi_ref = psi if not math.isfinite(s.psi_ref_rad) else s.psi_ref_rad
            psi_ref = psi_ref + float(setpoint.yaw_rate_rad_s) * dt
            # keep the target within reach of the heading error limit
            e = clamp(wrap_heading_error(psi_ref - psi), -g.hdg.err_max_rad, g.hdg.err_max_rad)
            psi_ref = float(wrap_heading_error(psi + e))

        # ---- desired roll / pitch (eqs. 48-50) or sticks
        hold = s.saturated
        if setpoint.horizontal == Horizontal.POSITION:
            po = s.pos_out
            des = desired_attitude(po.d_lat, po.d_lon, po.d_dot_lat, po.d_dot_lon, po.int_lat, po.int_lon,
                                   psi, g.des)
        else:
            # sticks are relative to the hover attitude: K_phiSS (eq. 49) is added here too
            des = {"phi_true": clamp(float(setpoint.roll_rad) + g.des.roll_trim_rad, -g.des.tilt_max_rad,
                                     g.des.tilt_max_rad),
                   "theta_true": clamp(float(setpoint.pitch_rad), -g.des.tilt_max_rad, g.des.tilt_max_rad),
                   "tilt_sat": 0.0}
        att_state, att = attitude_step(s.att, des["phi_true"], des["theta_true"], phi, theta, p, q, g.att, dt,
                                       hold_integral=hold)

        # ---- altitude target and collective
        alt_hat = s.alt.alt_hat_m if s.alt.initialized else baro
        alt_ref = s.alt_ref_m if math.isfinite(s.alt_ref_m) else alt_hat
        ref_rate = 0.0
        if setpoint.vertical == Vertical.ALTITUDE:
            goal = float(setpoint.alt_m)
            rate = abs(float(setpoint.climb_rate_m_s))
            if math.isfinite(rate):
                step = clamp(goal - alt_ref, -rate * dt, rate * dt)
                alt_ref += step
                ref_rate = step / dt if abs(goal - alt_ref) > 1e-9 else 0.0
            else:
                alt_ref = goal
        elif setpoint.vertical == Vertical.CLIMB_RATE:
            rate = float(setpoint.climb_rate_m_s) if math.isfinite(setpoint.climb_rate_m_s) else 0.0
            alt_ref = clamp(alt_ref + rate * dt, alt_hat - g.alt.err_max_m, alt_hat + g.alt.err_max_m)
            ref_rate = rate
        if setpoint.vertical == Vertical.COLLECTIVE:
            alt_state, alt = altitude_step(dataclasses.replace(s.alt, int_alt=0.0), alt_hat, 0.0, baro, g.alt, dt,
                                           hold_integral=True, climb_meas_m_s=s.climb_meas_m_s)
            u_col = clamp(float(setpoint.collective), g.alt.col_min, g.alt.col_max)
            alt = dict(alt, u_col=u_col, col_sat=float(u_col != setpoint.collective))
            alt_ref = alt_state.alt_hat_m
        else:
            alt_state, alt = altitude_step(s.alt, alt_ref, ref_rate, baro, g.alt, dt,
                                           climb_meas_m_s=s.climb_meas_m_s)
            u_col = alt["u_col"]

        # ---- CCPM mixing (link.swashplate), saturation back to the integrators
        servos, mix_sat = swashplate.mix_limited(u_col, att["u_lon"], att["u_lat"])

        # ---- heading lock
        hdg_state, hdg = heading_step(s.hdg, psi_ref, psi, r, g.hdg, dt)

        sat = bool(mix_sat or att["cyc_sat"] or des["tilt_sat"])
        (t1, n1, x1, r1), (t2, n2, x2, r2), (t4, n4, x4, r4), (t6, n6, x6, r6) = g.servo
        swash = (servo_out(servos[0], t1, n1, x1, r1), servo_out(servos[1], t2, n2, x2, r2),
                 servo_out(servos[2], t6, n6, x6, r6))
        # the tail carries the main-rotor torque: trim plus a collective feed-forward, then Opt_Tail
        d_tail = g.tail_trim + g.tail_col_ff * (u_col - g.alt.col_hover) + hdg["opt_tail"]
        tail = servo_out(d_tail, t4, n4, x4, r4)

        # as in run_4hz: the fields the 4 Hz run owns kept
        self.state = ControllerState(pos=s.pos, pos_out=s.pos_out, att=att_state, alt=alt_state, hdg=hdg_state,
                                     thr=thr_state, alt_ref_m=alt_ref, psi_ref_rad=psi_ref, t4_us=s.t4_us,
                                     t12_us=int(t_us), saturated=sat, climb_meas_m_s=s.climb_meas_m_s)
        po = s.pos_out
        tel: dict[str, float] = {}
        tel.update({k: float(v) for k, v in des.items()})
        tel.update({k: float(v) for k, v in att.items()})
        tel.update({k: float(v) for k, v in alt.items()})
        tel.update({k: float(v) for k, v in hdg.items()})
        tel.update({"d_lat": po.d_lat, "d_lon": po.d_lon, "dist": po.dist, "ddot_lat": po.d_dot_lat,
                    "ddot_lon": po.d_dot_lon, "speed": po.speed, "int_lat": po.int_lat, "int_lon": po.int_lon,
                    "int_err": po.int_err, "alt_ref": alt_ref, "psi_ref": psi_ref, "throttle": throttle,
                    "mix_sat": float(mix_sat), "sat": float(sat), "tail_cmd": d_tail, "spooled": 1.0})
        out = ControlOutput(swash=swash, tail=tail, throttle=throttle, saturated=sat, telemetry=tel,
                            spooled=True)
        self._last = out
        return out

    def _idle_output(self, g: Gains, throttle: float, sat: bool, tel: dict) -> ControlOutput:
        servos = swashplate.mix(g.col_ground, 0.0, 0.0)
        (t1, n1, x1, r1), (t2, n2, x2, r2), (t4, n4, x4, r4), (t6, n6, x6, r6) = g.servo
        swash = (servo_out(servos[0], t1, n1, x1, r1), servo_out(servos[1], t2, n2, x2, r2),
                 servo_out(servos[2], t6, n6, x6, r6))
        tail = servo_out(g.tail_trim, t4, n4, x4, r4)
        return ControlOutput(swash=swash, tail=tail, throttle=throttle, saturated=sat, telemetry=tel,
                             spooled=False)


def telemetry_selection(telemetry: Mapping[str, float], sel: int) -> dict[str, float]:
    """TLM_NVF_SEL: 0 none, 1 the report's selected variables, 2 everything."""
    if sel <= 0:
        return {}
    if sel == 1:
        return {k: telemetry[k] for k in REPORT_SELECTED if k in telemetry}
    return dict(telemetry)
