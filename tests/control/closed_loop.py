"""In-process closed loop for the control tests: plant model + estimator + FlightController + scheduler.

Not a test module itself (no ``test_`` prefix); ``test_closed_loop.py`` uses it and
``python -m tests.control.closed_loop`` prints the figures for tuning.

The command computed from sample k acts from sample k + 2, as over the HIL link
(``link.hil.DEFAULT_LATENCY_SAMPLES``).  GPS goes to local NED through
``link.geo.geodetic_to_ned`` (pymap3d); the baro altitude is taken relative to the
home elevation.  The estimator is the real gyro-compensated tilt sensor and compass
if ``autopilot.estimation`` offers a recursive one, else the stand-in below (the
report's Sec. IV.C with errata E7, E8, E10-E13), which runs on every sample.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from autopilot import params as P
from autopilot.control import FlightController, Setpoint
from autopilot.estimation.inertial_nav import InertialNav, InsGains
from autopilot.estimation.rotations import euler_to_dcm, euler_to_quat
from autopilot.scheduler import Scheduler
from link import geo
from link.hil import DEFAULT_LATENCY_SAMPLES, INITIAL_COMMAND
from link.units import FT_M, wrap_pi


@dataclass(frozen=True, slots=True)
class Estimate:
    """Stand-in for autopilot.estimation.AttitudeEstimate (same field names)."""
    t_us: int
    quat: tuple
    euler_rad: tuple
    rates_b_rad_s: tuple
    gyro_bias_b_rad_s: tuple
    valid: bool


class GyroTiltCompass:
    """The report's gyro-compensated tilt sensor and compass, corrected (E7, E8, E10-E13).

    l = 3rd row of T_IB (the gravity direction in body axes):
    l_hat = (I + dt M(w)) l (E7), l = alpha (-f/|f|) + (1 - alpha) l_hat, renormalised (E8, E13);
    theta = asin(-l13), phi = atan2(l23, l33) (E9); yaw propagated with (q s_phi + r c_phi)/c_theta
    (E10) and blended with the tilt-compensated compass plus declination, wrapped (E11, E12).
    """

    def __init__(self, mag_hard_iron_gauss=(0.0, 0.0, 0.0), declination_rad=0.0, alpha=0.02,
                 rate_tau_s=0.03, bias_gain=0.0):
        self.alpha = alpha
        self.hard_iron = np.asarray(mag_hard_iron_gauss, dtype=float)    # from a calibration
        self.decl = declination_rad
        self.rate_tau = rate_tau_s
        self.l = None
        self.psi = 0.0
        self.rates = np.zeros(3)
        self.t_prev = None
        self.bias_gain = bias_gain        # gyro-bias integral gain (roll/pitch axes from gravity)
        self.bias = np.zeros(3)
        self.acc_ned = np.zeros(3)        # GPS-derived acceleration (compensates the specific force)
        self._v_prev = None
        self._tv_prev = None

    def gps(self, t_us: int, vel_ned_m_s) -> None:
        """GPS velocity -> a low-passed NED acceleration, removed from the accelerometer (E13)."""
        v = np.asarray(vel_ned_m_s, dtype=float)
        if self._v_prev is not None and t_us > self._tv_prev:
            a = (v - self._v_prev) / ((t_us - self._tv_prev) * 1e-6)
            self.acc_ned += 0.5 * (a - self.acc_ned)
        self._v_prev, self._tv_prev = v, t_us

    def _compass(self, m, phi, theta):
        mx, my, mz = m
        cp, sp, ct, st_ = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
        xh = mx * ct + my * sp * st_ + mz * cp * st_
        yh = my * cp - mz * sp
        return math.atan2(-yh, xh) + self.decl

    def update(self, s) -> Estimate:
        f = np.asarray(s.accel_b_m_s2, dtype=float)
        w = np.asarray(s.gyro_b_rad_s, dtype=float) - self.bias
        m = np.asarray(s.mag_b_gauss, dtype=float) - self.hard_iron
        dt = 1 / 120 if self.t_prev is None else (s.t_us - self.t_prev) * 1e-6
        self.t_prev = s.t_us
        if self.l is not None:
            phi_, th_ = math.atan2(self.l[1], self.l[2]), math.asin(max(-1, min(1, -self.l[0])))
            f = f - euler_to_dcm((phi_, th_, self.psi)) @ self.acc_ned
        l_meas = -f / max(np.linalg.norm(f), 1e-6)
        if self.l is None:
            self.l = l_meas
            phi, theta = math.atan2(l_meas[1], l_meas[2]), math.asin(max(-1, min(1, -l_meas[0])))
            self.psi = self._compass(m, phi, theta)
            self.rates = w.copy()
        p, q, r = w
        M = np.array([[0.0, r, -q], [-r, 0.0, p], [q, -p, 0.0]])
        l_hat = self.l + dt * (M @ self.l)
        phi0 = math.atan2(self.l[1], self.l[2])
        theta0 = math.asin(max(-1.0, min(1.0, -self.l[0])))
        if self.bias_gain > 0.0:
            # the gravity residual, as a rotation: drives the bias of the axes perpendicular to g
            self.bias += self.bias_gain * dt * np.cross(l_hat, l_meas)
        l_new = self.alpha * l_meas + (1 - self.alpha) * l_hat
        self.l = l_new / np.linalg.norm(l_new)
        theta = math.asin(max(-1.0, min(1.0, -self.l[0])))
        phi = math.atan2(self.l[1], self.l[2])
        psi_hat = self.psi + dt * (q * math.sin(phi0) + r * math.cos(phi0)) / math.cos(theta0)
        psi_meas = self._compass(m, phi, theta)
        self.psi = float(wrap_pi(psi_hat + self.alpha * float(wrap_pi(psi_meas - psi_hat))))
        a = dt / (self.rate_tau + dt)
        self.rates = self.rates + a * (w - self.rates)
        return Estimate(s.t_us, (0.0, 0.0, 0.0, 1.0), (phi, theta, self.psi), tuple(self.rates),
                        tuple(self.bias), True)


class TruthWithErrors:
    """Stand-in for an estimator meeting the issue's figure (attitude RMS under 2 deg).

    Truth attitude plus, per axis, a Gauss-Markov error (``bias_deg``, correlation ``tau_s``:
    the slow errors of a complementary filter: gyro bias, accelerations read as tilt) and white
    noise (``noise_deg``); rates are the measured gyro through a ``rate_tau_s`` low-pass.
    """

    def __init__(self, seed=0, bias_deg=(1.2, 1.2, 2.0), noise_deg=0.3, tau_s=10.0, rate_tau_s=0.03,
                 dt=1 / 120):
        self.rng = np.random.default_rng(seed + 1000)
        self.sig = np.radians(bias_deg)
        self.noise = math.radians(noise_deg)
        self.phi = math.exp(-dt / tau_s)
        self.err = self.sig * self.rng.standard_normal(3)
        self.rates = None
        self.a = dt / (rate_tau_s + dt)

    def update(self, s, truth) -> Estimate:
        self.err = self.err * self.phi + self.sig * math.sqrt(1 - self.phi ** 2) * self.rng.standard_normal(3)
        e = np.asarray(truth.euler_rad) + self.err + self.noise * self.rng.standard_normal(3)
        w = np.asarray(s.gyro_b_rad_s, dtype=float)
        self.rates = w.copy() if self.rates is None else self.rates + self.a * (w - self.rates)
        return Estimate(s.t_us, truth.quat, (float(e[0]), float(e[1]), float(wrap_pi(e[2]))),
                        tuple(self.rates), (0.0, 0.0, 0.0), True)


def _nav(ins, t_us, pos_ned, vel_ned):
    """The position loop's input as the vehicle builds it: the INS horizontally (INS_ENABLE), else the GPS."""
    if ins is None or not ins.valid_at(t_us):
        return pos_ned, vel_ned
    (n, e), (vn, ve) = ins.pos_ne, ins.vel_ne
    return (n, e, pos_ned[2]), (vn, ve, vel_ned[2])


@dataclass
class FlightResult:
    t_s: np.ndarray
    err_h_m: np.ndarray          # truth horizontal distance to the target
    err_v_m: np.ndarray          # truth altitude minus target altitude (up +)
    err_ctl_m: np.ndarray        # horizontal error with the GPS's own (random-walk) error added back:
                                 # what the controller can be held to
    err_vctl_m: np.ndarray       # altitude error with the baro's own drift added back
    hdg_err_deg: np.ndarray      # true heading minus the target heading
    att_err_deg: np.ndarray      # (N, 2) estimated minus true roll, pitch
    yaw_err_deg: np.ndarray
    crashed: bool
    sched: dict
    tail_sat_frac: float
    max_tilt_deg: float
    gps_err_m: np.ndarray | None = None    # the GPS's own horizontal error (issue 10: truth <= its 95 % + 1 m)

    def window(self, t0: float):
        k = self.t_s >= t0
        return self.err_h_m[k], self.err_v_m[k]

    def figures(self, t0: float) -> dict:
        if self.t_s[-1] < t0:
            return {"crashed": self.crashed, "t_end": float(self.t_s[-1])}
        h, v = self.window(t0)
        k = self.t_s >= t0
        return {"h95_m": float(np.percentile(h, 95)), "h_max_m": float(h.max()),
                "ctl95_m": float(np.percentile(self.err_ctl_m[k], 95)),
                "vctl_max_m": float(np.abs(self.err_vctl_m[k]).max()),
                "hdg_max_deg": float(np.abs(self.hdg_err_deg[k]).max()),
                "v_max_m": float(np.abs(v).max()), "v95_m": float(np.percentile(np.abs(v), 95)),
                "v_mean_m": float(v.mean()),
                "att_rms_deg": float(np.sqrt(np.mean(self.att_err_deg[k] ** 2))),
                "yaw_rms_deg": float(np.sqrt(np.mean(self.yaw_err_deg[k] ** 2))),
                "crashed": self.crashed, "tail_sat": self.tail_sat_frac, "max_tilt_deg": self.max_tilt_deg,
                "gps95_m": float(np.percentile(self.gps_err_m[k], 95)) if self.gps_err_m is not None else None}


def fly(duration_s: float = 80.0, start_ne_m=(60 * FT_M, -8 * FT_M), alt_m: float = 30 * FT_M,
        heading_deg: float = -142.0, sensors: str = "report", wind=(3.0, 270.0, 1.0), seed: int = 1,
        params: dict | None = None, estimator: str = "truth_errors", est_alpha: float = 0.003,
        warmup_s: float = 1.5, est_gains: dict | None = None, speed_max_m_s: float = math.nan) -> FlightResult:
    """The report's flight test: hover start at ``start_ne_m`` from the target, hold the target.

    The helicopter starts hovering (``reset_hover``) over home; the target is at
    ``-start_ne_m`` (so the start is 60 ft north and 8 ft west of it).  For the first
    ``warmup_s`` the hover trim is held while the estimator aligns (on a real field the
    estimator aligns on the ground before take-off).
    """
    from plant.model import Helicopter
    from plant.params import SENSOR_PROFILES

    home = (*geo.DEFAULT_HOME[:3], heading_deg)
    heli = Helicopter(sensors=sensors, seed=seed, home=home, wind=wind, rate_hz=120)
    heli.reset_hover(alt_m)
    decl = geo.declination_rad(*home[:3])
    est = GyroTiltCompass(SENSOR_PROFILES[sensors].mag_hard_iron_gauss, decl, alpha=est_alpha)
    est_t = TruthWithErrors(seed)
    real = None
    if estimator in ("mekf", "gyro_tilt_compass", "quest_pseudo"):
        from autopilot.estimation import EST_NAMES, make_estimator
        t = next(k for k, v in EST_NAMES.items() if v == estimator)
        gains = dict(est_gains or {})
        if estimator == "gyro_tilt_compass" and est_gains is None:
            d = {**P.defaults(), **(params or {})}     # EST_ALPHA per 120 Hz sample, EST_GYRO_TAU
            gains = {"alpha": d["EST_ALPHA"], "gyro_tau_s": d["EST_GYRO_TAU"]}
        real = make_estimator(t, rate_hz=120, mag_ref_ned=geo.magnetic_field_ned_nt(*home[:3]),
                              declination_rad=decl, **gains)
        hard_iron = np.asarray(SENSOR_PROFILES[sensors].mag_hard_iron_gauss)   # from a calibration
    fc = FlightController(params, airborne=True)
    d_all = {**P.defaults(), **(params or {})}
    ins = InertialNav(InsGains.from_params(d_all)) if d_all["INS_ENABLE"] else None
    sched = Scheduler()
    target = (-start_ne_m[0], -start_ne_m[1])
    sp = Setpoint.hover(*target, alt_m, math.radians(heading_deg), speed_max_m_s=speed_max_m_s)
    pending = deque([INITIAL_COMMAND] * 0)
    trim = heli.hover_trim()
    for _ in range(DEFAULT_LATENCY_SAMPLES):
        pending.append(trim)
    cmd = trim
    pos_ned, vel_ned = None, None
    n = int(round(duration_s * 120))
    t_s = np.empty(n)
    eh = np.empty(n)
    ec = np.empty(n)
    eg = np.empty(n)
    evc = np.empty(n)
    hd = np.empty(n)
    ev = np.empty(n)
    att = np.empty((n, 2))
    yaw = np.empty(n)
    tail_sat = 0
    runs12 = 0
    max_tilt = 0.0
    e = None
    baro_sum, baro_n = 0.0, 0
    for i in range(n):
        sample, gps, truth = heli.step(pending.popleft())
        baro_sum += sample.pressure_alt_m - home[2]
        baro_n += 1
        if real is not None:
            e = real.update(sample.t_us, sample.gyro_b_rad_s, sample.accel_b_m_s2,
                            np.asarray(sample.mag_b_gauss) - hard_iron)
        elif estimator == "gyro_tilt":
            e = est.update(sample)
        elif estimator == "truth_errors":
            e = est_t.update(sample, truth)
        else:   # "truth"
            e = Estimate(sample.t_us, truth.quat, truth.euler_rad, truth.gyro_b_rad_s, (0, 0, 0), True)
        if gps is not None and gps.fix_type >= 3:
            pos_ned = geo.geodetic_to_ned(gps.lat_deg, gps.lon_deg, gps.alt_m, *home[:3])
            vel_ned = gps.vel_n_m_s
            est.gps(gps.t_us, vel_ned)
            if real is not None:
                real.update_gps_velocity(gps.t_us, vel_ned)
            if ins is not None:
                ins.correct(gps.t_us, pos_ned[:2], vel_ned[:2])
        if ins is not None:
            # the stand-in estimators carry no quaternion: the INS rotates with their Euler angles
            ins.propagate(sample.t_us, sample.accel_b_m_s2, e.quat if real is not None else euler_to_quat(e.euler_rad))
        for name in sched.due(sample.t_us):
            if name == "position_filter" and pos_ned is not None:
                pv = _nav(ins, sample.t_us, pos_ned, vel_ned)
                fc.run_4hz(sample.t_us, *pv, sp)
            elif name == "control" and sample.t_us >= warmup_s * 1e6 and e.valid:
                # the mean of the baro samples since the last run (anti-aliasing before 12 Hz)
                out = fc.run_12hz(sample.t_us, e, baro_sum / baro_n, sp)
                baro_sum, baro_n = 0.0, 0
                cmd = out.to_command(sample.t_us)
                tail_sat += out.telemetry.get("tail_sat", 0.0) > 0
                runs12 += 1
        pending.append(cmd)
        st = heli.state
        t_s[i] = sample.t_us * 1e-6
        eh[i] = math.hypot(st[0] - target[0], st[1] - target[1])
        ge = heli.gps.err
        ec[i] = math.hypot(st[0] + ge[0] - target[0], st[1] + ge[1] - target[1])
        eg[i] = math.hypot(ge[0], ge[1])
        ev[i] = -st[2] - alt_m
        evc[i] = ev[i] + heli.imu.baro_drift_m
        hd[i] = math.degrees(float(wrap_pi(truth.euler_rad[2] - sp.heading_rad)))
        att[i] = np.degrees([e.euler_rad[0] - truth.euler_rad[0], e.euler_rad[1] - truth.euler_rad[1]])
        yaw[i] = math.degrees(float(wrap_pi(e.euler_rad[2] - truth.euler_rad[2])))
        max_tilt = max(max_tilt, math.degrees(max(abs(truth.euler_rad[0]), abs(truth.euler_rad[1]))))
        if heli.crashed and i > 0:
            t_s, eh, ec, ev, eg = t_s[:i + 1], eh[:i + 1], ec[:i + 1], ev[:i + 1], eg[:i + 1]
            evc, hd = evc[:i + 1], hd[:i + 1]
            att, yaw = att[:i + 1], yaw[:i + 1]
            break
    return FlightResult(t_s, eh, ev, ec, evc, hd, att, yaw, heli.crashed, sched.summary(),
                        tail_sat / max(runs12, 1), max_tilt, eg)


if __name__ == "__main__":
    import sys
    import time
    t0 = time.time()
    r = fly(float(sys.argv[1]) if len(sys.argv) > 1 else 80.0)
    print(f"wall {time.time() - t0:.1f} s")
    print(r.figures(20.0))
    for tt in range(0, int(r.t_s[-1]) + 1, 5):
        k = min(int(tt * 120), len(r.t_s) - 1)
        print(f"t={r.t_s[k]:5.1f}  h={r.err_h_m[k]:6.2f}  v={r.err_v_m[k]:+6.2f}")


def takeoff(duration_s: float = 30.0, alt_m: float = 30 * FT_M, heading_deg: float = -142.0,
            sensors: str = "report", wind=(3.0, 270.0, 1.0), seed: int = 1, estimator: str = "mekf",
            params: dict | None = None):
    """From the ground at home: arm, spool up, climb at MIS_TKO_SPEED to ``alt_m``, hold over home.

    Returns (t_s, height_m (CG rise above its rest height), throttle, spooled, rotor_rpm, crashed).
    """
    from plant.model import Helicopter
    from plant.params import SENSOR_PROFILES
    from autopilot.estimation import EST_NAMES, make_estimator

    d = {**P.defaults(), **(params or {})}
    home = (*geo.DEFAULT_HOME[:3], heading_deg)
    heli = Helicopter(sensors=sensors, seed=seed, home=home, wind=wind, rate_hz=120)
    heli.reset_on_ground()
    decl = geo.declination_rad(*home[:3])
    t = next(k for k, v in EST_NAMES.items() if v == estimator)
    gains = {"alpha": d["EST_ALPHA"], "gyro_tau_s": d["EST_GYRO_TAU"]} if estimator == "gyro_tilt_compass" else {}
    est = make_estimator(t, rate_hz=120, mag_ref_ned=geo.magnetic_field_ned_nt(*home[:3]), declination_rad=decl,
                         **gains)
    hard_iron = np.asarray(SENSOR_PROFILES[sensors].mag_hard_iron_gauss)
    fc = FlightController(params)
    ins = InertialNav(InsGains.from_params(d)) if d["INS_ENABLE"] else None
    sched = Scheduler()
    sp = Setpoint.hover(0.0, 0.0, alt_m, math.radians(heading_deg), climb_rate_m_s=d["MIS_TKO_SPEED"])
    pending = deque([INITIAL_COMMAND] * DEFAULT_LATENCY_SAMPLES)
    cmd = INITIAL_COMMAND
    pos_ned = vel_ned = None
    baro0 = None
    baro_sum, baro_n = 0.0, 0
    rows = []
    out = None
    h0 = -heli.state[2]                              # CG height at rest
    for i in range(int(round(duration_s * 120))):
        sample, gps, truth = heli.step(pending.popleft())
        if baro0 is None:
            baro0 = sample.pressure_alt_m            # the home baro reference, taken on the ground
        baro_sum += sample.pressure_alt_m - baro0
        baro_n += 1
        e = est.update(sample.t_us, sample.gyro_b_rad_s, sample.accel_b_m_s2,
                       np.asarray(sample.mag_b_gauss) - hard_iron)
        if gps is not None and gps.fix_type >= 3:
            pos_ned = geo.geodetic_to_ned(gps.lat_deg, gps.lon_deg, gps.alt_m, *home[:3])
            vel_ned = gps.vel_n_m_s
            est.update_gps_velocity(gps.t_us, vel_ned)
            if ins is not None:
                ins.correct(gps.t_us, pos_ned[:2], vel_ned[:2])
        if ins is not None and e.valid:
            ins.propagate(sample.t_us, sample.accel_b_m_s2, e.quat)
        for name in sched.due(sample.t_us):
            if name == "position_filter" and pos_ned is not None:
                fc.run_4hz(sample.t_us, *_nav(ins, sample.t_us, pos_ned, vel_ned), sp)
            elif name == "control" and e.valid:
                out = fc.run_12hz(sample.t_us, e, baro_sum / baro_n, sp)
                baro_sum, baro_n = 0.0, 0
                cmd = out.to_command(sample.t_us, armed=True)
        pending.append(cmd)
        rows.append((sample.t_us * 1e-6, -heli.state[2] - h0, cmd.throttle,
                     bool(out.spooled) if out else False, heli.rotor_rpm))
        if heli.crashed:
            break
    a = np.array([r[:3] + (float(r[3]), r[4]) for r in rows])
    return a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], heli.crashed


def fly_vehicle(seed: int = 1, arm_at_s: float = 5.0, heading_deg: float = -142.0, hover_s: float = 60.0,
                settle_s: float = 20.0, params: dict | None = None, est_type: int | None = None,
                sensors: str = "report", wind=(3.0, 270.0, 1.0)):
    """The report's flight test through the real ``autopilot.vehicle.Vehicle`` (estimator, INS, guidance,
    scheduler), from the ground: arm at ``arm_at_s``, take off to 30 ft over home, reposition 60 ft S /
    8 ft E at ``heading_deg``; the command from sample k acts from sample k + 2 (HIL latency).

    Returns ``(h95_m, alt_max_m, tilt_max_deg, gps95_m)`` (truth; the GPS's own 95 % error) over
    ``hover_s`` after ``settle_s``, or None on a crash.
    """
    import tempfile

    from autopilot.vehicle import Vehicle
    from plant.model import Helicopter

    v = Vehicle(rate_hz=120, workdir=tempfile.mkdtemp())
    for k, x in (params or {}).items():
        assert v.params.set(k, x)[1] is None, k
    if est_type is not None:
        v.params.set("EST_TYPE", est_type)
    heli = Helicopter(sensors=sensors, seed=seed, wind=wind)
    heli.reset_on_ground()
    pending = deque([INITIAL_COMMAND] * DEFAULT_LATENCY_SAMPLES)
    home = geo.DEFAULT_HOME
    tn, te = -60 * FT_M, 8 * FT_M
    alt = 30 * FT_M
    tgt = geo.ned_to_geodetic(tn, te, 0.0, home[0], home[1], home[2])
    rec = []

    def step(n):
        for _ in range(n):
            s, g, tr = heli.step(pending.popleft())
            if g:
                v.on_gps(g)
            pending.append(v.on_sensor(s))
            st = heli.state
            rec.append((math.hypot(st[0] - tn, st[1] - te), -st[2] - alt,
                        max(abs(tr.euler_rad[0]), abs(tr.euler_rad[1])), math.hypot(*heli.gps.err[:2])))
            if heli.crashed:
                return False
        return True

    step(int(round(120 * arm_at_s)))
    v.arm(False)
    v.takeoff(None)
    while v.guidance.mode.name == "AUTO_TAKEOFF":
        if not step(12) or len(rec) > 120 * 120:
            return None
    v.reposition(tgt[0], tgt[1], home[2] + alt, math.radians(heading_deg), None, True)
    i0 = len(rec)
    if not step(int(round(120 * (settle_s + hover_s)))):
        return None
    a = np.array(rec[i0 + int(round(120 * settle_s)):])
    return (float(np.percentile(a[:, 0], 95)), float(np.abs(a[:, 1]).max()), float(np.degrees(a[:, 2].max())),
            float(np.percentile(a[:, 3], 95)))
