"""The helicopter as one object: dynamics + servos + governor + environment + sensors (pure, no I/O).

    heli = Helicopter(sensors="typical", seed=0, home=DEFAULT_HOME, wind=(3.0, 270.0, 1.0))
    heli.reset_hover(alt_m=9.144)
    cmd = heli.hover_trim()
    sample, gps_or_none, truth = heli.step(cmd)

``step`` advances one sensor period (1/rate_hz) with ``cmd`` applied at the
servo inputs (the HIL latency is the caller's business: see plant.process).
Every random source (turbulence, sensor noise and biases, GPS) derives from
``seed`` through one numpy SeedSequence, so a run is a function of the seed
and the commands only.
"""
from __future__ import annotations

import math

import numpy as np

from link import geo, swashplate
from link.hil import ActuatorCommand, SensorSample, TruthState, DEFAULT_GPS_RATE_HZ
from plant import dynamics as dyn
from plant.actuation import (ACTUATE, ACTUATE_RK4, A_GOV_INT, A_JITTER, A_LINK, A_N, A_OM_T, A_Q_ENG, A_SERVO,
                             A_TURB, CONTACTS, O_GOV_DRAWN, O_N, O_U, RK4, advance)
from plant.params import (G_M_S2, ISA_LAPSE_K_M, ISA_P0_PA, ISA_T0_K, R_AIR, SENSOR_PROFILES, TREX600,
                          TURB_LENGTH_M, TURB_V_REF_MIN_M_S, HeliParams)
from plant.sensors import ALL_FIELDS, SENSE_CONSTANTS, Gps, Imu, NoiseBlock

GROUND_ZONE_D = dyn.GROUND_ZONE_D       # CG deeper than this (NED d, m): the skids are evaluated
MAX_DT_S = 1.0 / 100.0          # integration step bound: 120 Hz -> 1 RK4 step, 200 Hz -> 1, 50 Hz -> 2
_U = [[float(v) for v in row] for row in swashplate.UNMIX]   # the shared CCPM geometry, as floats
_OUT_R, _OUT_PT, _PT_W, _OUT_VMAX = dyn.OUT_R, dyn.OUT_PT, dyn.PT_W, dyn.OUT_VMAX
_OUT_COUNT = dyn.OUT_VMAX + 1
_OUT_SAME = dyn.OUT_SAME
_new = tuple.__new__                 # a NamedTuple built without its Python __new__ frame (120 a second)


def unmix_fast(ch1: float, ch2: float, ch6: float) -> tuple[float, float, float]:
    """``link.swashplate.unmix`` in pure floats (same matrix; a test checks they agree)."""
    return (_U[0][0] * ch1 + _U[0][1] * ch2 + _U[0][2] * ch6,
            _U[1][0] * ch1 + _U[1][1] * ch2 + _U[1][2] * ch6,
            _U[2][0] * ch1 + _U[2][1] * ch2 + _U[2][2] * ch6)


class Helicopter:
    """A T-Rex 600 class helicopter at ``home`` (lat, lon, alt AMSL m, heading deg)."""

    def __init__(self, params: HeliParams | None = None, sensors: str = "ideal", seed: int = 0,
                 home=geo.DEFAULT_HOME, wind=(0.0, 0.0, 0.0), rate_hz: float = 120.0,
                 gps_rate_hz: float | None = None):
        self.P = P = params or TREX600
        self.rate_hz = float(rate_hz)
        self.dt = 1.0 / self.rate_hz
        self.n_sub = max(1, math.ceil(self.dt / MAX_DT_S - 1e-9))
        self.home = tuple(float(x) for x in home)
        self.profile = SENSOR_PROFILES[sensors]
        # the profile's receiver rate unless the caller fixes one (link.hil default: DEFAULT_GPS_RATE_HZ)
        self.gps_rate_hz = float(gps_rate_hz if gps_rate_hz is not None else
                                 (self.profile.gps_rate_hz or DEFAULT_GPS_RATE_HZ))
        self.f = dyn.make_derivative(P)
        self._skids = self.f.skids.copy()          # the skid points and their anchors, as the kernels read them
        self._out = np.zeros(O_N)                 # the kernels' output (dyn.OUT_*, then _O_*)
        self._cos_crash_tilt = math.cos(P.CRASH_TILT_RAD)
        ss = np.random.SeedSequence(int(seed))
        rng_turb, rng_imu, rng_gps, rng_gov = (np.random.default_rng(c) for c in ss.spawn(4))
        lat0, lon0, alt0, _ = self.home
        self.mag_ned_gauss = tuple(float(x) * 1e-5 for x in geo.magnetic_field_ned_nt(lat0, lon0, alt0))
        self.imu = Imu(self.profile, rng_imu, self.rate_hz, self.mag_ned_gauss, P.TR_GEAR)
        self.gps = Gps(self.profile, rng_gps, self.rate_hz, self.gps_rate_hz)
        # truth lat/lon: local linearisation of pymap3d's NED->geodetic at home (< 1 cm within 1 km)
        la_n, lo_n, _ = geo.ned_to_geodetic(100.0, 0.0, 0.0, lat0, lon0, alt0)
        la_e, lo_e, _ = geo.ned_to_geodetic(0.0, 100.0, 0.0, lat0, lon0, alt0)
        self._dlat_dn, self._dlon_dn = (la_n - lat0) / 100.0, (lo_n - lon0) / 100.0
        self._dlat_de, self._dlon_de = (la_e - lat0) / 100.0, (lo_e - lon0) / 100.0
        # wind: steady from FROM_DEG plus first-order Gauss-Markov (Dryden-like) turbulence
        speed, from_deg, gust = (list(wind) + [0.0, 0.0, 0.0])[:3]
        fr = math.radians(from_deg)
        self.wind_steady = (-speed * math.cos(fr), -speed * math.sin(fr), 0.0)
        self.gust = float(gust)
        tau = TURB_LENGTH_M / max(speed, TURB_V_REF_MIN_M_S)
        self._turb_phi = math.exp(-self.dt / tau)
        k = math.sqrt(1.0 - self._turb_phi ** 2) * self.gust
        self._turb_kick = (k, k, 0.5 * k)
        self._turb_noise = NoiseBlock(rng_turb, 3)
        self._gov_noise = NoiseBlock(rng_gov, 1)
        self._jit_phi = math.exp(-self.dt / P.GOV_JITTER_TAU_S)
        self._jit_kick = math.sqrt(1.0 - self._jit_phi ** 2) * P.GOV_JITTER
        self._trim = None
        c = dict(dt=self.dt, g=G_M_S2 if P.GRAVITY else 0.0, mr_h=P.MR_H_M, zh_min=0.6 * P.MR_R_M,
                 zh_max=3.0 * P.MR_R_M, mr_r=P.MR_R_M, ge_exp=2.0, bus_v=P.BUS_V, om_nom=P.MR_OMEGA_NOM,
                 home_alt=self.home[2], isa_t0=ISA_T0_K, isa_lapse=ISA_LAPSE_K_M, isa_p0=ISA_P0_PA,
                 isa_exp=dyn.ISA_EXP, r_air=R_AIR, isa_t0_lapse=ISA_T0_K / ISA_LAPSE_K_M, inv_isa_exp=1.0 / dyn.ISA_EXP)
        assert list(c) == SENSE_CONSTANTS
        self._cm = np.array([float(v) for v in c.values()])     # the model's constants of plant.sensors._sense
        self.reset_on_ground()
        # load the kernel from numba's cache (or compile it) now, on scratch data, not in the first step
        advance(ACTUATE, 0.0, 0.0, 0.0, 0.0, 0.0, self._act.copy(), self._ring.copy(), self._k, np.zeros(3), 0,
                 np.zeros(1), 0, 1.2, tuple(self.s), False, self._skids.copy(), self.f.c, self.dt, np.zeros(O_N))

    # ------------------------------------------------------------------ resets
    def _reset_common(self, state, servo, om_target, q_int):
        self.s = list(state)
        self.k = 0
        self.t_us = 0
        self.crashed = False
        self.crash_reason = ""
        self._k = self._constants()
        self._air = dyn.isa(self.home[2] - state[2])
        nd = int(round(self.P.SERVO_DELAY_S * self.rate_hz))
        # the servos, the wind's turbulence and the governor (the kernel actuate's state, see _A_*): servo
        # output arms ch1, ch2, ch6, tail, the same after the slop (what the head sees), turbulence NED,
        # governor jitter, target speed, integral and motor torque; then the transport delay's ring
        a = self._act = np.zeros(A_N)
        a[A_SERVO:A_SERVO + 4] = servo
        a[A_LINK:A_LINK + 4] = servo
        a[A_OM_T], a[A_GOV_INT], a[A_Q_ENG] = om_target, q_int, q_int
        self._ring = np.array([[float(x) for x in servo]] * nd).reshape(nd, 4)
        self.psi = 0.0
        self.anchors = None
        self._skids[:, 3] = 0.0
        self._n_contact = 0
        self.on_ground = False
        self._update_contacts(first=True)
        self.gps.history.clear()
        self.gps.k_prev = 0

    def reset_on_ground(self):
        """On the ground at home, nose at the home heading, rotor stopped, servos centred."""
        P = self.P
        depth = P.MASS_KG * G_M_S2 / (len(P.SKID_POINTS) * P.GROUND_K_N_M) if P.GRAVITY else 0.0
        d = -P.SKID_POINTS[0][2] + depth
        q = dyn.quat_from_euler(0.0, 0.0, math.radians(self.home[3]))
        self._reset_common((0.0, 0.0, d, 0.0, 0.0, 0.0, *q, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                           (0.0, 0.0, 0.0, 0.0), 0.0, 0.0)

    def reset_hover(self, alt_m: float = 9.144):
        """Hovering trimmed with the CG ``alt_m`` above home (30 ft by default), rotor at speed."""
        tr = self._solve_trim()
        q = dyn.quat_from_euler(tr["roll"], tr["pitch"], math.radians(self.home[3]))
        st = (0.0, 0.0, -alt_m, 0.0, 0.0, 0.0, *q, 0.0, 0.0, 0.0,
              tr["a1"], tr["b1"], tr["vi"], tr["om"], tr["c1"], tr["d1"])
        c = self.hover_trim()
        self._reset_common(st, (*c.swash, c.tail), tr["om"], tr["q_eng"])

    # ------------------------------------------------------------------ trim
    def _inputs(self, ch1, ch2, ch6, tail, q_eng, wind, rho):
        P = self.P
        u_col, u_lon, u_lat = unmix_fast(ch1, ch2, ch6)
        return (P.COL_MID_RAD + P.COL_HALF_RAD * u_col, -P.K_CYC * u_lon, P.K_CYC * u_lat,
                P.TR_MID_RAD + P.TR_HALF_RAD * tail, q_eng, *wind, rho)

    def _solve_trim(self):
        if self._trim is not None:
            return self._trim
        from scipy.optimize import fsolve
        P = self.P
        rho = dyn.isa(self.home[2] + 9.0)[2]
        yaw = math.radians(self.home[3])

        def om_set(q_eng):
            # the governor's set speed with its droop under load (model.step)
            return P.MR_OMEGA_NOM - P.GOV_DROOP_RAD_S_NM * q_eng

        def resid(x):
            u_col, u_lon, u_lat, tail, roll, pitch, vi, q_eng, a1, b1, c1, d1 = x
            s = (0, 0, -50, 0, 0, 0, *dyn.quat_from_euler(roll, pitch, yaw), 0, 0, 0, a1, b1, vi,
                 om_set(q_eng), c1, d1)
            ch = swashplate.mix(u_col, u_lon, u_lat)
            ds = self.f(s, self._inputs(*ch, tail, q_eng, self.wind_steady, rho), None)
            return [ds[3], ds[4], ds[5] - 0.0, ds[10] * 10, ds[11] * 10, ds[12] * 10, ds[15], ds[16],
                    ds[13] * 10, ds[14] * 10, ds[17] * 10, ds[18] * 10]

        x0 = [0.15, 0.0, 0.05, 0.0, 0.0, 0.0, 3.0, 2.5, 0.0, 0.0, 0.0, 0.0]
        x, info, ok, msg = fsolve(resid, x0, full_output=True, xtol=1e-12)
        if ok != 1 or max(abs(v) for v in resid(x)) > 1e-6:
            raise RuntimeError(f"hover trim did not converge: {msg}")
        keys = ("u_col", "u_lon", "u_lat", "tail", "roll", "pitch", "vi", "q_eng", "a1", "b1", "c1", "d1")
        self._trim = {k: float(v) for k, v in zip(keys, x)}
        self._trim["om"] = om_set(self._trim["q_eng"])
        return self._trim

    def hover_trim(self) -> ActuatorCommand:
        """Servo values that hold a hover (still air or the steady wind), throttle at nominal rpm."""
        tr = self._solve_trim()
        return ActuatorCommand(t_us=self.t_us, swash=tuple(swashplate.mix(tr["u_col"], tr["u_lon"], tr["u_lat"])),
                               tail=tr["tail"], throttle=self.P.THR_NOM, armed=True)

    @property
    def trim(self) -> dict:
        """Hover trim: plate commands, tail, attitude (rad), inflow (m/s), motor torque (N m), flapping (rad)."""
        return dict(self._solve_trim())

    # ------------------------------------------------------------------ step
    def _update_contacts(self, first=False):
        """Skid anchors, on_ground, and crash detection (impact, tip-over, blade strike), at the state now."""
        if self.s[2] <= GROUND_ZONE_D:
            self._no_contacts()
            return
        sk = self._skids
        for i, a in enumerate(self.anchors or (None,) * 4):       # the kernel reads the anchors from the array
            if a is None:
                sk[i, 3] = 0.0
            else:
                sk[i, 3:] = (1.0, a[0], a[1])
        self._contacts_done(self._kernel(CONTACTS, True, self.dt).tolist(), first)

    def _kernel(self, mode: int, ground: bool, h: float) -> np.ndarray:
        """:func:`advance` without the actuators (``RK4`` or ``CONTACTS`` at the state now)."""
        return advance(mode, 0.0, 0.0, 0.0, 0.0, 0.0, self._act, self._ring, self._k, self._turb_noise.arr, 0,
                        self._gov_noise.arr, 0, 0.0, tuple(self.s), ground, self._skids, self.f.c, h, self._out)

    def _no_contacts(self):
        self.anchors = None
        self._n_contact = 0
        self.on_ground = False
        self._skids[:, 3] = 0.0

    def _contacts_done(self, o: list, first: bool):
        """The skids' contacts (:func:`plant.dynamics._contacts`) finished from the kernel's output ``o`` (see
        ``dyn.OUT_*``): the bristles slide (``math.hypot``, CPython's), then the crash checks.  ``self._skids``
        follows the anchors (a row is written when its anchor changes)."""
        if o[_OUT_SAME]:                   # the same points in contact, none can slide: the anchors stand
            if not first and not self.crashed:
                self._crash_checks(o, False, self._n_contact)
            return
        old = self.anchors
        sk = self._skids
        anchors = [None, None, None, None]
        newly = False
        for i in range(4):
            b = _OUT_PT + _PT_W * i
            a0 = old[i] if old is not None else None
            if not o[b]:
                if a0 is not None:
                    sk[i, 3] = 0.0
                continue
            pn, pe, dn, de, lim = o[b + 2:b + 7]
            if a0 is None:
                anc = (pn, pe)
                newly = True
            else:
                anc = a0
            dist = math.hypot(dn, de)
            if dist > lim:
                k = lim / dist
                anc = (pn - dn * k, pe - de * k)
            anchors[i] = anc
            if anc is not a0:
                sk[i, 3] = 1.0
                sk[i, 4] = anc[0]
                sk[i, 5] = anc[1]
        count = int(o[_OUT_COUNT])
        if not first and not self.crashed:
            self._crash_checks(o, newly, count)
        self.anchors = anchors if count else None
        self._n_contact = count
        self.on_ground = count >= 3

    def _crash_checks(self, o: list, newly: bool, count: int):
        """Impact (a new contact sinking fast), tip-over, blade strike, from the kernel's output ``o``."""
        P = self.P
        r6, r7, r8 = o[_OUT_R + 6:_OUT_R + 9]
        vsink = o[_OUT_VMAX]
        if newly and vsink > P.CRASH_V_M_S:
            self._crash(f"hard impact {vsink:.1f} m/s")
        elif count and r8 < self._cos_crash_tilt:
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, r8))))
            self._crash(f"tipped over ({tilt:.0f} deg)")
        elif self.s[16] > 0.3 * P.MR_OMEGA_NOM:
            d_hub = self.s[2] - P.MR_H_M * r8
            if d_hub + P.MR_R_M * math.sqrt(r6 ** 2 + r7 ** 2) > 0.0:
                self._crash("main rotor struck the ground")

    def _crash(self, why: str):
        self.crashed = True
        self.crash_reason = why
        s = self.s
        s[3] = s[4] = s[5] = s[10] = s[11] = s[12] = 0.0
        s[13] = s[14] = s[15] = s[16] = s[17] = s[18] = 0.0

    def _constants(self) -> np.ndarray:
        """The parameters :func:`actuate` reads, bound once, in its order."""
        P, dt = self.P, self.dt
        return np.array([P.SERVO_TRAVEL, P.SERVO_DEADBAND, 0.5 * P.SERVO_SLOP, P.THR_MIN, P.THR_NOM, 1.2 * P.THR_NOM,
                         P.MR_OMEGA_NOM, P.GOV_DROOP_RAD_S_NM, P.GOV_RAMP_RAD_S2 * dt, P.MOTOR_Q_MAX_NM,
                         P.MOTOR_P_MAX_W, P.GOV_KI, P.GOV_KP, P.COL_MID_RAD, P.COL_HALF_RAD, P.K_CYC, P.TR_MID_RAD,
                         P.TR_HALF_RAD, *(P.SERVO_RATE_S * dt,) * 3, P.SERVO_TAIL_RATE_S * dt,
                         self._turb_phi, *self._turb_kick, *self.wind_steady, self._jit_phi, self._jit_kick, dt,
                         1.0 if self.gust > 0.0 else 0.0, *(x for row in _U for x in row)], dtype=float)

    # the actuator state's views (the kernel's array, see _reset_common)
    servo = property(lambda self: self._act[A_SERVO:A_SERVO + 4].tolist(), doc="servo output arms ch1 ch2 ch6 tail")
    linkage = property(lambda self: self._act[A_LINK:A_LINK + 4].tolist(), doc="the servos after the slop")
    turb = property(lambda self: self._act[A_TURB:A_TURB + 3].tolist(), doc="turbulence, NED, m/s")
    jitter = property(lambda self: float(self._act[A_JITTER]), doc="governor set-speed jitter, fraction")
    om_target = property(lambda self: float(self._act[A_OM_T]), doc="governor target speed, rad/s")
    gov_int = property(lambda self: float(self._act[A_GOV_INT]), doc="governor integral, N m")
    q_eng = property(lambda self: float(self._act[A_Q_ENG]), doc="motor torque, N m")

    def step(self, cmd: ActuatorCommand, truth: bool = True):
        """Advance one sensor period with ``cmd`` at the servo inputs.

        Returns ``(SensorSample, GpsSample | None, TruthState)`` at the new time ``t_us``
        (``truth`` False: None in its place, for a caller that sends the truth at a lower rate).
        """
        dt = self.dt
        s0 = self.s
        om = s0[16]
        zt = self._turb_noise
        izt = zt.row() if self.gust > 0.0 else 0
        zg = self._gov_noise
        izg = zg.ready()                 # the governor's jitter takes it only when the governor runs
        o = self._out
        integrate = not self.crashed
        ground = s0[2] > GROUND_ZONE_D
        c0, c1, c2 = cmd.swash
        h = dt / self.n_sub
        ol = advance(ACTUATE_RK4 if integrate else ACTUATE, float(c0), float(c1), float(c2), float(cmd.tail),
                      float(cmd.throttle) if cmd.armed else 0.0, self._act, self._ring, self._k, zt.arr, izt, zg.arr,
                      izg, self._air[2], tuple(s0), ground, self._skids, self.f.c, h, o).tolist()
        zg.i += int(ol[O_GOV_DRAWN])
        if integrate:
            for j in range(self.n_sub):
                if j:
                    ground = self.s[2] > GROUND_ZONE_D
                    ol = self._kernel(RK4, ground, h).tolist()
                self.s = ol[:19]
                if ground:             # the skids' contacts (the anchors are in self._skids, see _contacts_done)
                    if ol[_OUT_COUNT] < 0.0:
                        self._no_contacts()
                    else:
                        self._contacts_done(ol, False)
                elif self.anchors is not None:
                    self._update_contacts()
            R = ol[_OUT_R:_OUT_R + 9]
        else:
            R = dyn.rot_body_to_ned(*self.s[6:10])
        wn, we, wd, q_eng = ol[O_U + 5], ol[O_U + 6], ol[O_U + 7], ol[O_U + 4]
        rate_hz = self.rate_hz
        s = self.s
        self.k = k = self.k + 1
        self.t_us = t_us = int(round(k * 1_000_000 / rate_hz))          # link.hil.sample_time_us
        n, e, d, vn, ve, vd, qx, qy, qz, qw, p, q, r, _, _, _, om1 = s[:17]
        self.psi = psi = (self.psi + 0.5 * (om + om1) * dt) % (2.0 * math.pi * 2.0)
        if self.crashed:                   # the kernel reads the state and rotation from its output array
            o[:19] = s
            o[_OUT_R:_OUT_R + 9] = R
        acc, gyr, mag, p_hpa, diff, p_alt, temp, f_b, self._air = self.imu.sense(
            self._out, (s0[3], s0[4], s0[5]), (wn, we, wd), q_eng, psi, self._cm)
        sample = _new(SensorSample, (t_us, acc, gyr, mag, p_hpa, diff, p_alt, temp, ALL_FIELDS))
        vel = (vn, ve, vd)
        gps_m = self.gps
        gps_m.history.append(((n, e, d), vel))
        gps = None
        if gps_m.due(k, self.rate_hz, self.gps_rate_hz):
            h0 = self.home
            lg = getattr(self, "_local_geo", None)
            if lg is None or lg.origin != h0[:3]:       # pymap3d, linearised per 100 m cube (link.geo)
                lg = self._local_geo = geo.LocalGeodetic(*h0[:3])
            gps = gps_m.sample(t_us, lg.to_geodetic)
        if not truth:
            return sample, gps, None
        h0 = self.home
        lat = h0[0] + self._dlat_dn * n + self._dlat_de * e
        lon = h0[1] + self._dlon_dn * n + self._dlon_de * e
        return sample, gps, TruthState((qx, qy, qz, qw), dyn.euler_from_quat(qx, qy, qz, qw), f_b, (p, q, r),
                                       lat, lon, h0[2] - d, vel)

    # ------------------------------------------------------------------ views
    @property
    def state(self) -> tuple:
        """The 17-float state (see plant.dynamics)."""
        return tuple(self.s)

    @property
    def rotor_rpm(self) -> float:
        return self.s[16] * 60.0 / (2.0 * math.pi)
